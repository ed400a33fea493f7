"""Drag valley and its bottom (taem_guidance.laws.valley) and ``taem valley`` (thesis Secs. 4.2-4.3, 4.5)."""

import csv
import json

import numpy as np
import pytest
from matplotlib.image import imread
from scipy.interpolate import RegularGridInterpolator

from taem_guidance.cli.main import main
from taem_guidance.cli.valley import FIGURE_DPI, FIGURE_SIZE_IN
from taem_guidance.laws.qeg import QegMode, solve_qeg
from taem_guidance.laws.valley import (
    ValleyGrid, contour_velocities_fps, default_altitudes_ft, default_energies_ft, default_velocities_fps,
    drag_valley, valley_bottom,
)
from taem_sim.constants import RAD_TO_DEG
from taem_sim.dynamics import altitude_from_energy_ft, energy_height_ft


@pytest.fixture(scope="module", params=list(QegMode), ids=lambda mode: mode.name)
def grid(request) -> ValleyGrid:
    return drag_valley(request.param)


def test_default_grid_is_that_of_rangeopt_m():
    velocities, altitudes = default_velocities_fps(), default_altitudes_ft()
    assert (velocities[0], velocities[-1], velocities.size) == (300.0, 1650.0, 136)
    assert (altitudes[0], altitudes[-1], altitudes.size) == (8000.0, 80000.0, 73)


def test_grid_holds_the_pointwise_qeg_solution(grid):
    assert grid.drag_lbf.shape == (grid.altitude_ft.size, grid.velocity_fps.size)
    i, j = 40, 60
    point = solve_qeg(grid.mode, grid.velocity_fps[j], grid.altitude_ft[i])
    assert grid.drag_lbf[i, j] == point.drag_lbf
    assert grid.flight_path_angle_rad[i, j] == point.flight_path_angle_rad
    # The slow-and-high corner has no QEG solution (the blank upper left of Figs. 4.1, 4.5).
    assert np.isnan(grid.drag_lbf[-1, 0]) and np.isnan(grid.alpha_deg[-1, 0])
    solved = np.isfinite(grid.drag_lbf)
    np.testing.assert_array_equal(solved, np.isfinite(grid.dynamic_pressure_psf))


def test_cdpqeg_valley_covers_more_of_the_v_h_plane_than_cvqeg():
    # Sec. 4.3: "The CDPQEG drag valley covers more of the V-h space".
    solved = {mode: np.isfinite(drag_valley(mode).drag_lbf) for mode in QegMode}
    assert solved[QegMode.CDPQEG].sum() > solved[QegMode.CVQEG].sum()


def test_bottom_lies_on_its_energy_contour_and_is_the_least_drag_there(grid):
    bottom = valley_bottom(grid, default_energies_ft())
    assert bottom.is_interior.all()
    np.testing.assert_allclose(energy_height_ft(bottom.velocity_fps, bottom.altitude_ft), bottom.energy_height_ft,
                               rtol=1e-12)
    interpolate = RegularGridInterpolator((grid.altitude_ft, grid.velocity_fps), grid.drag_lbf)
    for energy, velocity, drag in zip(bottom.energy_height_ft, bottom.velocity_fps, bottom.drag_lbf):
        # Neighbours along the contour (RangeOpt.m samples every 5 ft/s) have more drag.
        for offset_fps in (-5.0, -1.0, 1.0, 5.0):
            neighbour_velocity = velocity + offset_fps
            neighbour_altitude = altitude_from_energy_ft(energy, neighbour_velocity)
            assert interpolate([neighbour_altitude, neighbour_velocity])[0] > drag


def test_bilinear_bottom_agrees_with_qeg_solved_along_the_contour(grid):
    # The bottom from the interpolated grid against the QEG solved directly at each contour sample.
    bottom = valley_bottom(grid, default_energies_ft())
    for energy, velocity, drag in zip(bottom.energy_height_ft, bottom.velocity_fps, bottom.drag_lbf):
        contour_velocity = contour_velocities_fps(grid, energy, 1.0)
        direct = solve_qeg(grid.mode, contour_velocity, altitude_from_energy_ft(energy, contour_velocity)).drag_lbf
        k = int(np.nanargmin(direct))
        assert velocity == pytest.approx(contour_velocity[k], abs=10.0)
        assert drag == pytest.approx(direct[k], rel=2e-3)


def test_bottom_states_are_those_of_figs_4_28_to_4_30():
    # Figs. 4.28-4.30 along the CDPQEG valley bottom: qbar 60-240 psf, alpha 4-11 deg, gamma
    # -20..10 deg (the figures' axis ranges); here alpha 4.2-10.0 deg, gamma -8.6..-5.8 deg.
    bottom = valley_bottom(drag_valley(QegMode.CDPQEG), default_energies_ft())
    assert np.all((bottom.dynamic_pressure_psf > 60.0) & (bottom.dynamic_pressure_psf < 240.0))
    assert np.all((bottom.alpha_deg > 4.0) & (bottom.alpha_deg < 11.0))
    gamma_deg = bottom.flight_path_angle_rad * RAD_TO_DEG
    assert np.all((gamma_deg > -10.0) & (gamma_deg < -5.0))
    # The bottom descends in speed and altitude with energy.
    assert np.all(np.diff(bottom.velocity_fps) < 0.0) and np.all(np.diff(bottom.altitude_ft) < 0.0)


def test_contour_outside_the_grid_has_no_bottom(grid):
    bottom = valley_bottom(grid, [1000.0, 1e6])
    assert np.isnan(bottom.velocity_fps).all() and np.isnan(bottom.drag_lbf).all()
    assert not bottom.is_interior.any()


def test_bad_grid_and_energies_are_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        drag_valley(QegMode.CDPQEG, [500.0, 400.0], [1e4, 2e4])
    with pytest.raises(ValueError, match="at least 2"):
        drag_valley(QegMode.CDPQEG, [500.0], [1e4, 2e4])
    with pytest.raises(ValueError, match="positive"):
        drag_valley(QegMode.CDPQEG, [0.0, 400.0], [1e4, 2e4])
    with pytest.raises(ValueError, match="energies_ft"):
        valley_bottom(drag_valley(QegMode.CDPQEG, [400.0, 500.0], [1e4, 2e4]), [np.nan])


def _read_csv(path) -> list[dict]:
    with open(path, newline="") as stream:
        return list(csv.DictReader(stream))


@pytest.mark.parametrize("mode", ["cdpqeg", "cvqeg"])
def test_valley_command_writes_csv_and_png(tmp_path, capsys, mode):
    assert main(["valley", "--mode", mode, "--out", str(tmp_path / "out"), "--contours", "6"]) == 0
    printed = capsys.readouterr().out.split()
    paths = [tmp_path / "out" / f"valley_{mode}{suffix}" for suffix in ("_grid.csv", "_bottom.csv", ".png")]
    assert printed == [str(path) for path in paths]
    grid_rows = _read_csv(paths[0])
    assert len(grid_rows) == 136 * 73
    assert list(grid_rows[0]) == ["velocity_fps", "altitude_ft", "drag_lbf", "alpha_deg", "flight_path_angle_deg",
                                  "dynamic_pressure_psf"]
    reference = drag_valley(QegMode[mode.upper()])
    assert float(grid_rows[60]["drag_lbf"]) == pytest.approx(reference.drag_lbf[0, 60], rel=1e-9)
    assert any(np.isnan(float(row["drag_lbf"])) for row in grid_rows)
    bottom_rows = _read_csv(paths[1])
    assert len(bottom_rows) == 6 and all(row["is_interior"] == "1" for row in bottom_rows)
    image = imread(paths[2])
    assert image.shape[:2] == (round(FIGURE_SIZE_IN[1] * FIGURE_DPI), round(FIGURE_SIZE_IN[0] * FIGURE_DPI))
    assert image[..., :3].std() > 0.1  # a picture, not a blank canvas


def test_valley_command_json_prints_the_paths(tmp_path, capsys):
    args = ["valley", "--out", str(tmp_path), "--v-max-fps", "800", "--h-max-ft", "40000", "--json"]
    assert main(args) == 0
    paths = json.loads(capsys.readouterr().out)
    assert set(paths) == {"grid_csv", "bottom_csv", "plot_png"}
    assert paths["plot_png"] == str(tmp_path / "valley_cdpqeg.png")
    assert len(_read_csv(paths["grid_csv"])) == 51 * 33


@pytest.mark.parametrize("args, message", [
    (["--v-step-fps", "0"], "step must be positive"),
    (["--h-min-ft", "50000", "--h-max-ft", "40000"], "must be above"),
    (["--v-min-fps", "-100"], "positive"),
    (["--v-min-fps", "300", "--v-max-fps", "305"], "at least 2"),
    (["--v-step-fps", "0.001", "--h-step-ft", "1"], "at most"),
    (["--contours", "0"], "at least 1"),
    (["--e-min-ft", "9e4", "--e-max-ft", "1e4"], "e-min <= e-max"),
])
def test_valley_command_rejects_bad_flags_in_one_line(tmp_path, capsys, args, message):
    assert main(["valley", "--out", str(tmp_path), *args]) == 2
    out, err = capsys.readouterr()
    assert out == "" and message in err and len(err.strip().splitlines()) == 1


def test_valley_command_refuses_a_file_as_output_directory(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("")
    assert main(["valley", "--out", str(target)]) == 2
    assert "not a directory" in capsys.readouterr().err
