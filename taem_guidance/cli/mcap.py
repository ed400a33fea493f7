"""``taem mcap``: inspect a flight recording (``info``) and rewrite a truncated one whole (``recover``).

A recording is a rosbag2 bag folder (``metadata.yaml`` beside the ``.mcap``) or a bare ``.mcap`` file.
"""

import argparse
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.recording.definitions import RecordingError
from taem_guidance.recording.mcap_io import ReadEnd, Recording, load_recording, read_bag_metadata, recover_recording
from taem_sim.stamps import NS_PER_S


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("mcap", help="inspect or recover an MCAP flight recording", description=__doc__)
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    info = actions.add_parser("info", help="topics, types, message counts and time span of a recording")
    info.add_argument("file", type=Path, help="recording: bag folder or MCAP file")
    info.set_defaults(func=run_info)
    recover = actions.add_parser(
        "recover", help="rewrite the readable part of a truncated or damaged recording as a complete file",
        description="Reads IN chunk by chunk, skips damaged chunks, stops at a cut-off tail and writes every "
                    "message it could read to OUT, with summary and index: a new bag folder whose metadata.yaml "
                    "describes what was recovered, or a bare file if OUT ends in .mcap.")
    recover.add_argument("input", type=Path, help="recording to recover (bag folder or MCAP file, e.g. from a "
                                                  "killed recorder)")
    recover.add_argument("output", type=Path, help="new bag folder (or NAME.mcap file) to write (must not exist)")
    recover.set_defaults(func=run_recover)


def run_info(args: argparse.Namespace) -> int:
    try:
        recording = load_recording(args.file)
    except RecordingError as error:
        raise UsageError(str(error)) from None
    first_ns, last_ns = recording.log_time_span_ns()
    counts = recording.message_counts()
    if recording.bag_folder is not None:
        print(f"bag folder  {recording.bag_folder}  ({_metadata_check(recording)})")
    print(f"file        {recording.path} ({recording.path.stat().st_size} bytes)")
    print(f"written by  {recording.library}")
    print(f"messages    {len(recording.messages)} on {len(recording.topics)} topics")
    print(f"log time    {first_ns / NS_PER_S:.3f} .. {last_ns / NS_PER_S:.3f} s "
          f"(span {(last_ns - first_ns) / NS_PER_S:.3f} s)")
    width = max((len(topic) for topic in recording.topics), default=5)
    for topic, info in sorted(recording.topics.items()):
        print(f"  {topic:<{width}}  {counts[topic]:8d}  {info.type_name}")
    return 0


def _metadata_check(recording: Recording) -> str:
    """Whether the bag's metadata.yaml counts what the file holds (it lags after a killed recorder)."""
    info = read_bag_metadata(recording.bag_folder)
    said = {entry["topic_metadata"]["name"]: entry["message_count"]
            for entry in info.get("topics_with_message_count") or []}
    if said == recording.message_counts():
        return "metadata.yaml agrees with the file"
    return (f"metadata.yaml says {info.get('message_count')} messages on {len(said)} topics, the file has "
            f"{len(recording.messages)} on {len(recording.topics)}: `taem mcap recover` writes a consistent bag")


def run_recover(args: argparse.Namespace) -> int:
    try:
        result = recover_recording(args.input, args.output)
    except RecordingError as error:
        raise UsageError(str(error)) from None
    if result.input_end is ReadEnd.COMPLETE:
        state = "the input was complete"
    else:
        state = f"the input's last {result.lost_tail_bytes} bytes could not be read ({result.input_end.value})"
    skipped = ""
    if result.damaged_chunks or result.orphan_messages:
        skipped = (f"; skipped {result.damaged_chunks} damaged chunks and {result.orphan_messages} "
                   "messages without a channel")
    print(f"recovered {result.messages} messages on {result.topics} topics into {args.output}: {state}{skipped}")
    return 0
