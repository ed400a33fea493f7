"""Flight recordings as MCAP files in rosbag2's layout: writing, reading, recovery. No rclpy here.

The layout is the one rosbag2's MCAP storage plugin writes (so ``ros2 bag``, Foxglove, ``rosbags``
and ``mcap_ros2`` read our files), described in rosbag2's docs/message_definition_encoding.md and
the MCAP ``ros2`` profile:

* file profile ``ros2``; one schema per message type, named ``pkg/msg/Type``, encoding
  ``ros2msg``: the type's .msg text, then each dependency's text after a line of 80 ``=`` and a
  line ``MSG: pkg/Type`` (dependencies depth-first, each once, in sorted order per message);
* one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (rosbag2's
  YAML, may be empty) and ``topic_type_hash`` (``RIHS01_...``, may be empty);
* messages carry the CDR bytes as received; log time = receipt time, publish time = the header
  stamp where the type starts with one.

Chunks are lz4-compressed (mcap-python writes zstd only with the ``zstandard`` package, which is
not installed here; every reader here reads lz4). They are closed by ``RecordingWriter.flush`` and
by size, never by mcap's own trigger, so every closed chunk also reaches the operating system at
once: a recorder killed with SIGKILL leaves a file readable up to its last closed chunk, and
``recover_recording`` rewrites that readable part as a complete file.

A recording is either a bare ``.mcap`` file or a rosbag2 **bag folder** (``BagWriter``): the folder
``NAME/`` holds ``NAME_0.mcap`` and the ``metadata.yaml`` rosbag2 (Jazzy, version 9) writes beside it:
storage ``mcap``, each topic's name, type, ``cdr``, offered QoS and type hash with its message
count, the start and duration of the log times, the file list. It is rewritten whenever a chunk
is closed, so after a SIGKILL it still describes the readable part of the file. Every reader here
takes either form (``recording_file``).
"""

import os
import shutil
import struct
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import yaml
from mcap.exceptions import McapError, RecordLengthLimitExceeded
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from taem_guidance.recording.definitions import RecordingError, SCHEMA_ENCODING

ROS2_PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
QOS_METADATA_KEY = "offered_qos_profiles"
TYPE_HASH_METADATA_KEY = "topic_type_hash"
LIBRARY = "taem_guidance.recording.mcap_io"
MCAP_MAGIC = b"\x89MCAP0\r\n"
MCAP_SUFFIX = ".mcap"
# rosbag2's bag folder (Jazzy): metadata.yaml version 9, offered QoS as a YAML list.
BAG_METADATA_FILE = "metadata.yaml"
BAG_METADATA_VERSION = 9
BAG_STORAGE_ID = "mcap"
BAG_ROS_DISTRO = "jazzy"

# Uncompressed message bytes after which a chunk is closed. Small enough that little is lost when
# the recorder dies; the recorder also closes chunks on a wall-clock period.
DEFAULT_CHUNK_SIZE_BYTES = 256 * 1024


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicInfo:
    """What a recording stores about one topic (one MCAP channel)."""

    topic: str
    type_name: str                  # pkg/msg/Type
    definition: str                 # ros2msg text with dependencies
    offered_qos_profiles: str = ""  # rosbag2's YAML list of the publishers' QoS, "" when unknown
    type_hash: str = ""             # RIHS01_<sha256 hex>, "" when unknown

    def channel_metadata(self) -> dict[str, str]:
        return {QOS_METADATA_KEY: self.offered_qos_profiles, TYPE_HASH_METADATA_KEY: self.type_hash}


class RecordingWriter:
    """Writes a flight recording; ``flush`` closes the open chunk and hands it to the OS.

    The file is created new (an existing file is never overwritten). Use as a context manager or
    call ``close``, which writes the summary section (schemas, channels, statistics, indexes).
    """

    def __init__(self, path: Path, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES, library: str = LIBRARY):
        if chunk_size_bytes <= 0:
            raise ValueError(f"chunk_size_bytes must be positive, got {chunk_size_bytes}")
        try:
            self._file = open(path, "xb")
        except FileExistsError:
            raise RecordingError(f"{path} already exists; choose a new file name") from None
        except OSError as error:
            raise RecordingError(f"cannot create {path}: {error.strerror}") from None
        self.path = Path(path)
        self._chunk_size_bytes = chunk_size_bytes
        # sys.maxsize: mcap's own size trigger never fires, flush() closes every chunk.
        self._mcap = Writer(self._file, chunk_size=sys.maxsize, compression=CompressionType.LZ4)
        self._mcap.start(profile=ROS2_PROFILE, library=library)
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._sequences: dict[int, int] = {}
        self._open_chunk_bytes = 0
        self._closed = False
        self.message_count = 0
        self.topics: dict[int, TopicInfo] = {}          # by channel id
        self.message_counts: dict[int, int] = {}         # by channel id
        self.log_time_span_ns: tuple[int, int] | None = None  # (first, last) log time written

    def add_topic(self, topic: TopicInfo) -> int:
        """Register a topic (and its type's schema, once per type); returns its channel id."""
        if topic.topic in self._channel_ids:
            raise RecordingError(f"topic {topic.topic} is already recorded")
        schema_id = self._schema_ids.get(topic.type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(topic.type_name, SCHEMA_ENCODING, topic.definition.encode())
            self._schema_ids[topic.type_name] = schema_id
        channel_id = self._mcap.register_channel(topic.topic, MESSAGE_ENCODING, schema_id, topic.channel_metadata())
        self._channel_ids[topic.topic] = channel_id
        self._sequences[channel_id] = 0
        self.topics[channel_id] = topic
        self.message_counts[channel_id] = 0
        return channel_id

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Add one message; closes the chunk once it holds ``chunk_size_bytes`` of messages."""
        self._sequences[channel_id] += 1
        self._mcap.add_message(channel_id, log_time=log_time_ns, data=data, publish_time=publish_time_ns,
                               sequence=self._sequences[channel_id])
        self.message_count += 1
        self.message_counts[channel_id] += 1
        span = self.log_time_span_ns
        self.log_time_span_ns = (log_time_ns, log_time_ns) if span is None else \
            (min(span[0], log_time_ns), max(span[1], log_time_ns))
        self._open_chunk_bytes += len(data)
        if self._open_chunk_bytes >= self._chunk_size_bytes:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it has messages) and pass everything written to the OS."""
        self._mcap.flush()
        self._open_chunk_bytes = 0

    def close(self) -> None:
        """Write the summary section and the footer, and close the file. Idempotent."""
        if not self._closed:
            self._closed = True
            self._mcap.finish()
            self._file.close()

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def size_bytes(self) -> int:
        """Bytes handed to the OS so far (the file's size after a flush)."""
        return self._file.tell()

    @property
    def location(self) -> Path:
        """What a user opens: the file (a bag folder for a ``BagWriter``)."""
        return self.path


# ---------------------------------------------------------------------------------------------
# rosbag2 bag folders
# ---------------------------------------------------------------------------------------------

def is_bag_folder_name(path: Path) -> bool:
    """Whether an output path names a bag folder (anything but a ``.mcap`` file name)."""
    return Path(path).suffix != MCAP_SUFFIX


def _qos_entries(offered_qos_profiles: str) -> list:
    """rosbag2 v9 writes the offered QoS as a YAML list; the channel metadata holds it as text."""
    try:
        entries = yaml.safe_load(offered_qos_profiles) if offered_qos_profiles else []
    except yaml.YAMLError:
        return []
    return entries if isinstance(entries, list) else []


def bag_metadata(storage_file: str, topics: list[TopicInfo], message_counts: list[int],
                 log_time_span_ns: tuple[int, int] | None) -> dict:
    """The ``metadata.yaml`` content rosbag2 (Jazzy) writes for one MCAP file of these topics.

    ``message_counts[i]`` belongs to ``topics[i]``; the start and duration are those of the log
    (receipt) times, as rosbag2's are of its receive times; (0, 0) without messages.
    """
    first_ns, last_ns = log_time_span_ns or (0, 0)
    total = sum(message_counts)

    def span() -> dict:  # a new dict each time: shared ones would become YAML anchors
        return {"starting_time": {"nanoseconds_since_epoch": first_ns}, "duration": {"nanoseconds": last_ns - first_ns}}

    return {"rosbag2_bagfile_information": {
        "version": BAG_METADATA_VERSION,
        "storage_identifier": BAG_STORAGE_ID,
        "duration": span()["duration"],
        "starting_time": span()["starting_time"],
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic.topic, "type": topic.type_name,
                                "serialization_format": MESSAGE_ENCODING,
                                "offered_qos_profiles": _qos_entries(topic.offered_qos_profiles),
                                "type_description_hash": topic.type_hash},
             "message_count": count}
            for topic, count in zip(topics, message_counts, strict=True)],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [storage_file],
        "files": [{"path": storage_file, **span(), "message_count": total}],
        "custom_data": None,
        "ros_distro": BAG_ROS_DISTRO,
    }}


def write_bag_metadata(folder: Path, metadata: dict) -> None:
    """Write ``folder/metadata.yaml`` atomically (a reader or a SIGKILL never sees half a file)."""
    path = Path(folder) / BAG_METADATA_FILE
    partial_path = path.with_name(f".{BAG_METADATA_FILE}.partial")
    partial_path.write_text(yaml.safe_dump(metadata, sort_keys=False))
    os.replace(partial_path, path)


def read_bag_metadata(folder: Path) -> dict:
    """The ``rosbag2_bagfile_information`` of a bag folder; ``RecordingError`` if unusable."""
    path = Path(folder) / BAG_METADATA_FILE
    try:
        document = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise RecordingError(f"{folder} is a folder without {BAG_METADATA_FILE}, so not a rosbag2 bag") from None
    except (OSError, yaml.YAMLError) as error:
        raise RecordingError(f"cannot read {path}: {error}") from None
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict) or not isinstance(info.get("relative_file_paths"), list):
        raise RecordingError(f"{path} is not rosbag2 metadata (no rosbag2_bagfile_information with "
                             "relative_file_paths)")
    return info


def recording_file(path: Path) -> Path:
    """The MCAP file of a recording: ``path`` itself, or the storage file of a bag folder."""
    path = Path(path)
    if not path.is_dir():
        return path
    info = read_bag_metadata(path)
    storage = info.get("storage_identifier")
    if storage != BAG_STORAGE_ID:
        raise RecordingError(f"{path} is a rosbag2 bag with storage {storage!r}; only {BAG_STORAGE_ID!r} is supported")
    files = info["relative_file_paths"]
    if len(files) != 1:
        raise RecordingError(f"{path} is a bag of {len(files)} files; only single-file bags are supported")
    return path / Path(files[0]).name


class BagWriter(RecordingWriter):
    """A ``RecordingWriter`` into a new rosbag2 bag folder: ``folder/<name>_0.mcap`` and
    ``folder/metadata.yaml``, rewritten at every closed chunk and at close."""

    def __init__(self, folder: Path, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES, library: str = LIBRARY):
        self.folder = Path(folder)
        try:
            self.folder.mkdir()
        except FileExistsError:
            raise RecordingError(f"{self.folder} already exists; choose a new bag folder name") from None
        except OSError as error:
            raise RecordingError(f"cannot create {self.folder}: {error.strerror}") from None
        try:
            super().__init__(self.folder / f"{self.folder.name}_0{MCAP_SUFFIX}", chunk_size_bytes, library)
            self._write_metadata()
        except BaseException:
            shutil.rmtree(self.folder, ignore_errors=True)
            raise

    @property
    def location(self) -> Path:
        return self.folder

    def _write_metadata(self) -> None:
        channels = sorted(self.topics)
        write_bag_metadata(self.folder, bag_metadata(
            self.path.name, [self.topics[c] for c in channels], [self.message_counts[c] for c in channels],
            self.log_time_span_ns))

    def add_topic(self, topic: TopicInfo) -> int:
        channel_id = super().add_topic(topic)
        self._write_metadata()
        return channel_id

    def flush(self) -> None:
        super().flush()
        self._write_metadata()

    def close(self) -> None:
        if not self._closed:
            super().close()
            self._write_metadata()


def open_writer(path: Path, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES, library: str = LIBRARY) -> RecordingWriter:
    """A bare MCAP file for a ``*.mcap`` path, a bag folder for any other."""
    writer_type = BagWriter if is_bag_folder_name(path) else RecordingWriter
    return writer_type(Path(path), chunk_size_bytes, library)


# ---------------------------------------------------------------------------------------------
# Reading and recovery
# ---------------------------------------------------------------------------------------------

class ReadEnd(Enum):
    """How reading a recording ended."""

    COMPLETE = "complete"    # footer reached: a properly closed file
    TRUNCATED = "truncated"  # the data stopped in the middle of a record (recorder killed)
    DAMAGED = "damaged"      # a record could not be parsed; nothing after it can be trusted


@dataclass(frozen=True)
class RecordedMessage:
    """One message as stored: the CDR bytes and the two times (ns)."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class ReadReport:
    """What reading a recording found, filled in while ``RecordingReader.messages`` runs."""

    end: ReadEnd | None = None
    detail: str = ""               # why reading stopped, when not COMPLETE
    messages: int = 0              # messages read
    chunks: int = 0                # chunks read
    damaged_chunks: int = 0        # chunks skipped: bad CRC or undecompressable, framing intact
    orphan_messages: int = 0       # messages skipped: their channel record was lost
    readable_bytes: int = 0        # offset up to which the file was read


class RecordingReader:
    """Reads a recording in file order, record by record, as far as it can be read.

    ``path`` is an MCAP file or a bag folder (read through its metadata.yaml). Opening checks that
    the file exists, is not empty, is MCAP and has the ``ros2`` profile (``RecordingError`` otherwise). ``messages()`` then yields every message it can read and never
    raises on a damaged or truncated file: it stops at the first record it cannot frame, skips
    chunks whose content is damaged, and says what it found in ``report``.
    """

    def __init__(self, path: Path):
        self.bag_folder = Path(path) if Path(path).is_dir() else None
        self.path = recording_file(path)
        if not self.path.exists():
            raise RecordingError(f"{self.path} does not exist")
        if not self.path.is_file():
            raise RecordingError(f"{self.path} is not a file")
        self.size_bytes = self.path.stat().st_size
        if self.size_bytes == 0:
            raise RecordingError(f"{self.path} is empty")
        with open(self.path, "rb") as stream:
            magic = stream.read(len(MCAP_MAGIC))
            if magic != MCAP_MAGIC:
                raise RecordingError(f"{self.path} is not an MCAP file (it does not start with the MCAP magic)")
            try:
                header = next(StreamReader(stream, skip_magic=True, record_size_limit=self.size_bytes).records)
            except (McapError, struct.error, ValueError):
                header = None
        if not isinstance(header, Header):
            raise RecordingError(f"{self.path} is damaged: no MCAP header record after the magic")
        if header.profile != ROS2_PROFILE:
            raise RecordingError(f"{self.path} has MCAP profile {header.profile!r}; only {ROS2_PROFILE!r} "
                                 "(ROS 2 / rosbag2) recordings are supported")
        self.library = header.library
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.report = ReadReport()

    def topics(self) -> dict[str, TopicInfo]:
        """The topics whose channel records have been read so far (all of them after ``messages()``)."""
        infos = {}
        for channel in self.channels.values():
            schema = self.schemas.get(channel.schema_id)
            infos[channel.topic] = TopicInfo(
                topic=channel.topic, type_name=schema.name if schema else "",
                definition=schema.data.decode(errors="replace") if schema else "",
                offered_qos_profiles=channel.metadata.get(QOS_METADATA_KEY, ""),
                type_hash=channel.metadata.get(TYPE_HASH_METADATA_KEY, ""))
        return infos

    def _content(self, record) -> Iterator[RecordedMessage]:
        """Take in one record read from the file or a chunk; yield it if it is a message."""
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Footer):
            self.report.end = ReadEnd.COMPLETE
        elif isinstance(record, Message):
            channel = self.channels.get(record.channel_id)
            if channel is None:
                self.report.orphan_messages += 1
                return
            schema = self.schemas.get(channel.schema_id)
            self.report.messages += 1
            yield RecordedMessage(channel.topic, schema.name if schema else "", record.log_time,
                                  record.publish_time, record.data)

    def messages(self) -> Iterator[RecordedMessage]:
        """Every readable message in file order (the order the recorder received them)."""
        report = self.report = ReadReport()
        with open(self.path, "rb") as stream:
            records = StreamReader(stream, emit_chunks=True, validate_crcs=False,
                                   record_size_limit=self.size_bytes).records
            while report.end is None:
                try:
                    record = next(records)
                except StopIteration:
                    report.end = ReadEnd.COMPLETE
                    break
                except (McapError, struct.error, ValueError) as error:
                    # The file stops inside a record: mcap's EndOfFile, a short read that fails to
                    # unpack, or a record longer than the file (the size limit). Elsewhere a
                    # record is garbage.
                    at_end = stream.tell() >= self.size_bytes or isinstance(error, RecordLengthLimitExceeded)
                    report.end = ReadEnd.TRUNCATED if at_end else ReadEnd.DAMAGED
                    report.detail = str(error) or type(error).__name__
                    break
                contents = [record]
                if isinstance(record, Chunk):
                    contents = self._chunk_contents(record, at_end=stream.tell() >= self.size_bytes)
                    if report.end is not None:
                        break
                report.readable_bytes = stream.tell()
                for content in contents:
                    yield from self._content(content)

    def _chunk_contents(self, chunk: Chunk, at_end: bool) -> list:
        """The records of a chunk; [] for a damaged chunk, which ends reading if it is the cut-off tail."""
        try:
            contents = breakup_chunk(chunk, validate_crc=True)
        # Decompressors raise their own types on garbage, so any error means a damaged chunk.
        # mcap returns a short read at the end of the file as a short chunk: that is the truncated
        # tail. Elsewhere the framing (and what follows) is intact and only this chunk is skipped.
        except Exception as error:  # noqa: BLE001
            if at_end:
                self.report.end, self.report.detail = ReadEnd.TRUNCATED, "the last chunk is cut off"
            else:
                self.report.damaged_chunks += 1
                self.report.detail = f"chunk before byte {self.report.readable_bytes}: {error}"
            return []
        self.report.chunks += 1
        return contents

    def describe_end(self) -> str:
        """One line on how reading ended, for error messages."""
        report = self.report
        read = f"{report.messages} messages in {report.chunks} chunks"
        if report.end is ReadEnd.TRUNCATED:
            return (f"{self.path} ends without the MCAP footer after {read} (the recorder was not stopped "
                    f"cleanly: killed?)")
        if report.end is ReadEnd.DAMAGED:
            return f"{self.path} is damaged at byte {report.readable_bytes} after {read}: {report.detail}"
        if report.damaged_chunks or report.orphan_messages:
            return (f"{self.path} has {report.damaged_chunks} damaged chunks and {report.orphan_messages} "
                    f"messages without a channel ({report.detail})")
        return f"{self.path}: {read}, complete"

    @property
    def intact(self) -> bool:
        """After ``messages()``: the file was complete and nothing in it was skipped."""
        report = self.report
        return report.end is ReadEnd.COMPLETE and not report.damaged_chunks and not report.orphan_messages


@dataclass
class Recording:
    """A whole recording in memory: its topics and its messages in file order."""

    path: Path                      # the MCAP file
    library: str
    topics: dict[str, TopicInfo]
    messages: list[RecordedMessage] = field(default_factory=list)
    bag_folder: Path | None = None  # the bag folder holding it, if read as one

    def message_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topics, 0)
        for message in self.messages:
            counts[message.topic] += 1
        return counts

    def log_time_span_ns(self) -> tuple[int, int]:
        """(first, last) log time, (0, 0) without messages."""
        if not self.messages:
            return 0, 0
        times = [message.log_time_ns for message in self.messages]
        return min(times), max(times)


def decoded_messages(recording: Recording, type_names: set[str]) -> Iterator[tuple[RecordedMessage, object]]:
    """The messages of ``type_names``, decoded by mcap_ros2 from the recording's own schemas
    (no ROS runtime needed): objects with the message's field names as attributes."""
    factory = DecoderFactory()
    decoders = {}
    for schema_id, info in enumerate(recording.topics.values(), start=1):
        if info.type_name in type_names and info.type_name not in decoders:
            schema = Schema(id=schema_id, name=info.type_name, encoding=SCHEMA_ENCODING, data=info.definition.encode())
            try:
                decoders[info.type_name] = factory.decoder_for(MESSAGE_ENCODING, schema)
            except (McapError, ValueError) as error:
                raise RecordingError(f"{recording.path}: cannot parse the schema of {info.type_name}: {error}") from None
    for message in recording.messages:
        decoder = decoders.get(message.type_name)
        if decoder is not None:
            try:
                yield message, decoder(message.data)
            except (McapError, ValueError, struct.error, IndexError) as error:
                raise RecordingError(f"{recording.path}: a {message.type_name} message on {message.topic} at "
                                     f"log time {message.log_time_ns} ns does not decode: {error}") from None


RECOVER_HINT = "`taem mcap recover IN OUT` rewrites its readable part as a complete file"


def load_recording(path: Path, topics: set[str] | None = None) -> Recording:
    """Read a complete recording (only ``topics`` if given); ``RecordingError`` if it is not intact."""
    reader = RecordingReader(path)
    messages = [message for message in reader.messages() if topics is None or message.topic in topics]
    if not reader.intact:
        raise RecordingError(f"{reader.describe_end()}; {RECOVER_HINT}")
    return Recording(reader.path, reader.library, reader.topics(), messages, reader.bag_folder)


@dataclass(frozen=True)
class RecoveryResult:
    """What ``recover_recording`` read and wrote."""

    messages: int
    topics: int
    input_end: ReadEnd
    damaged_chunks: int
    orphan_messages: int
    lost_tail_bytes: int          # bytes after the last readable record of the input


def recover_recording(source: Path, destination: Path) -> RecoveryResult:
    """Rewrite every readable message of ``source`` into a new, complete recording ``destination``.

    ``source`` is an MCAP file or a bag folder; ``destination`` a new bag folder, or a bare file
    when it ends in ``.mcap`` (``open_writer``). Reads chunk by chunk, skips damaged chunks, stops
    at a truncated or unparseable tail. The destination must not exist; it is removed again if
    writing fails. A bag folder's metadata.yaml then describes exactly what was recovered.
    """
    reader = RecordingReader(source)
    channel_ids: dict[str, int] = {}
    writer = open_writer(destination, library=reader.library or LIBRARY)  # refuses an existing path
    try:
        for message in reader.messages():
            channel_id = channel_ids.get(message.topic)
            if channel_id is None:
                channel_id = channel_ids[message.topic] = writer.add_topic(reader.topics()[message.topic])
            writer.write(channel_id, message.data, message.log_time_ns, message.publish_time_ns)
        # Topics whose channel survived without messages are kept too.
        for topic, info in reader.topics().items():
            if topic not in channel_ids and info.type_name:
                channel_ids[topic] = writer.add_topic(info)
        writer.close()
    except BaseException:
        writer.close()
        if isinstance(writer, BagWriter):
            shutil.rmtree(writer.folder, ignore_errors=True)
        else:
            writer.path.unlink(missing_ok=True)
        raise
    report = reader.report
    lost_tail_bytes = 0 if report.end is ReadEnd.COMPLETE else reader.size_bytes - report.readable_bytes
    return RecoveryResult(messages=writer.message_count, topics=len(channel_ids), input_end=report.end,
                          damaged_chunks=report.damaged_chunks, orphan_messages=report.orphan_messages,
                          lost_tail_bytes=lost_tail_bytes)
