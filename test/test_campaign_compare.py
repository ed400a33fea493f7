"""`taem campaign compare` and the statistics of a campaign's claims.

The statistics against independent values (closed forms, scipy's own binomial test); the paired
comparison on two folders whose rows are set by hand (so every count is known), and end to end
on two small real campaigns on the same draws.
"""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import binomtest

from taem_guidance.campaign.compare import COMPARISON_FIGURE, compare_campaigns, comparison_markdown
from taem_guidance.campaign.report import _miss_claim, summarize, summary_markdown
from taem_guidance.campaign.runner import (
    RESULTS_FILE, ROW_SCHEMA, CampaignSettings, campaign_code, code_change, rows_table, write_campaign_files,
)
from taem_guidance.campaign.spec import DispersionSpec
from taem_guidance.campaign.statistics import (
    bootstrap_interval, clopper_pearson, flights_needed, lower_bound, mcnemar_exact,
)
from taem_guidance.cli.main import main

# -- statistics --------------------------------------------------------------------------------


def test_with_no_failure_the_lower_bound_is_the_closed_form():
    # P(all n succeed | p) = p^n = 1 - confidence at the bound.
    for n in (10, 852, 5000):
        assert lower_bound(n, n, 0.90) == pytest.approx(0.10 ** (1.0 / n), rel=1e-12)


def test_lower_bound_agrees_with_scipys_one_sided_exact_interval():
    for successes, trials, confidence in ((497, 500, 0.90), (497, 500, 0.95), (9990, 10000, 0.90), (3, 7, 0.95)):
        scipy_low = binomtest(successes, trials, alternative="greater").proportion_ci(
            confidence_level=confidence, method="exact").low
        assert lower_bound(successes, trials, confidence) == pytest.approx(scipy_low, rel=1e-9)
    assert lower_bound(0, 10, 0.9) == 0.0 and lower_bound(0, 0, 0.9) == 0.0


def test_a_three_sigma_claim_at_90_percent_needs_852_flights_without_failure():
    assert flights_needed(0.9973, 0.90) == 852
    assert lower_bound(852, 852, 0.90) >= 0.9973 > lower_bound(851, 851, 0.90)
    with_one = flights_needed(0.9973, 0.90, failures=1)
    assert lower_bound(with_one - 1, with_one, 0.90) >= 0.9973 > lower_bound(with_one - 2, with_one - 1, 0.90)
    assert flights_needed(0.9973, 0.90, 5) > with_one > 852
    with pytest.raises(ValueError):
        flights_needed(1.0, 0.9)


def test_two_sided_interval_holds_the_one_sided_bounds():
    low, high = clopper_pearson(497, 500, 0.95)
    assert low < lower_bound(497, 500, 0.95) < 497 / 500 < high
    assert lower_bound(497, 500, 0.90) == pytest.approx(clopper_pearson(497, 500, 0.80)[0], rel=1e-12)


def test_mcnemar_exact_is_the_binomial_test_of_the_discordant_pairs():
    assert mcnemar_exact(7, 0) == pytest.approx(2 * 0.5 ** 7)
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(3, 5) == pytest.approx(binomtest(3, 8, 0.5).pvalue)
    assert mcnemar_exact(5, 3) == pytest.approx(mcnemar_exact(3, 5))


def test_bootstrap_interval_is_reproducible_and_holds_the_statistic():
    values = np.random.default_rng(1).normal(0.3, 1.0, 400)
    first = bootstrap_interval(values)
    assert first == bootstrap_interval(values)
    assert first[0] < np.median(values) < first[1]
    assert bootstrap_interval(np.array([np.nan])) is None
    low, high = bootstrap_interval(values, np.mean, confidence=0.95)
    assert low < 0.3 < high and high - low == pytest.approx(2 * 1.96 / 20, rel=0.2)


# -- the paired comparison ----------------------------------------------------------------------

FLIGHTS = 12


def _row(flight: int, success: bool, gain_pct: float, velocity_error_fps: float, altitude_error_ft: float) -> dict:
    row = {name: None for name in ROW_SCHEMA.names}
    row.update(flight=flight, success=success, end_reason="INTERFACE_ENERGY" if success else "GROUND_CONTACT",
               gain_pct=gain_pct, final_velocity_error_fps=velocity_error_fps,
               final_altitude_error_ft=altitude_error_ft, range_ft=500000.0, max_ld_range_ft=490000.0)
    return row


def _campaign(folder, rows, seed=7, spec=None, **guidance):
    folder.mkdir()
    settings = CampaignSettings(flights=FLIGHTS, seed=seed, guidance_parameters=guidance)
    write_campaign_files(folder, spec or DispersionSpec(), settings)
    pq.write_table(rows_table(rows), folder / RESULTS_FILE)
    return folder


@pytest.fixture()
def before_after(tmp_path):
    # A: flights 0-8 in the box, 9 and 10 out (slow), 11 failed. B: 9 and 10 join, 3 leaves, 11 succeeds.
    a = [_row(i, True, 2.0 + 0.01 * i, 1.0, 10.0) for i in range(9)]
    a += [_row(9, True, 2.0, -45.0, 600.0), _row(10, True, 2.1, -35.0, 100.0), _row(11, False, math.nan, 0, 0)]
    b = [_row(i, True, 2.0 + 0.01 * i - 0.05, 0.5, 5.0) for i in range(9)]
    b[3] = _row(3, True, 1.9, 31.0, 10.0)
    b += [_row(9, True, 1.95, -5.0, 50.0), _row(10, True, 2.05, 2.0, 10.0), _row(11, True, 1.0, 0.0, 0.0)]
    return (_campaign(tmp_path / "a", a), _campaign(tmp_path / "b", b, interface_reserve_per_wind_scatter=3.0))


def test_comparison_counts_the_flights_that_joined_and_left_the_box(before_after):
    summary = compare_campaigns(*before_after)
    assert summary["flights"] == FLIGHTS
    assert summary["joined_box"] == [9, 10, 11] and summary["left_box"] == [3]
    assert (summary["box_a"], summary["box_b"]) == (9, 11)
    assert summary["mcnemar_p"] == pytest.approx(binomtest(3, 4, 0.5).pvalue)
    assert summary["joined_success"] == [11] and summary["left_success"] == []
    assert summary["success_change"] == 1
    gain = summary["gain_difference_pct"]
    # The paired differences of the 11 flights both flew to the interface: -0.05 eight times, ...
    expected = [-0.05] * 8 + [1.9 - 2.03, 1.95 - 2.0, 2.05 - 2.1]
    assert gain["flights"] == 11 and gain["p50"] == pytest.approx(np.median(expected))
    assert gain["p50_ci95"][0] <= gain["p50"] <= gain["p50_ci95"][1]
    assert summary["settings_changes"] == {
        "guidance_parameters.interface_reserve_per_wind_scatter": ["3.0 (default)", 3.0]}
    assert summary["identical_flights"] == 0   # every flight moved


def test_flights_equal_but_for_the_machine_s_timings_count_as_identical(tmp_path):
    rows = [_row(i, True, 2.0, 1.0, 10.0) for i in range(FLIGHTS)]
    again = [{**row, "wall_time_s": 9.0, "worker": "elsewhere:1", "solve_time_max_s": 0.5} for row in rows]
    again[4] = {**again[4], "gain_pct": 2.0 + 1e-13}   # round-off is a difference
    summary = compare_campaigns(_campaign(tmp_path / "a", rows), _campaign(tmp_path / "b", again))
    assert summary["identical_flights"] == FLIGHTS - 1


def test_to_a_runway_the_misses_are_paired_and_elsewhere_not_reported(before_after, tmp_path):
    summary = compare_campaigns(*before_after)
    assert summary["target_miss_difference_ft"]["flights"] == 0
    assert "runway target miss" not in comparison_markdown(summary)
    a = [{**_row(i, True, -50.0, 1.0, 10.0), "target_miss_ft": 300.0 + 100.0 * i} for i in range(FLIGHTS)]
    b = [{**row, "target_miss_ft": row["target_miss_ft"] - (50.0 if row["flight"] % 3 else -20.0)} for row in a]
    summary = compare_campaigns(_campaign(tmp_path / "ra", a), _campaign(tmp_path / "rb", b))
    miss = summary["target_miss_difference_ft"]
    assert miss["flights"] == FLIGHTS and miss["p50"] == pytest.approx(-50.0) and miss["p95"] == pytest.approx(20.0)
    assert "| runway target miss (ft) | 12 |" in comparison_markdown(summary)


def test_compare_command_writes_json_markdown_and_figure(before_after, tmp_path, capsys):
    a, b = before_after
    assert main(["campaign", "compare", str(a), str(b), "--out", str(tmp_path / "cmp"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["joined_box"] == [9, 10, 11] and printed["left_box"] == [3]
    assert {"flights", "mcnemar_p", "gain_difference_pct"} <= set(printed)
    assert json.loads((tmp_path / "cmp" / "comparison.json").read_text()) == printed
    assert "joined 3, left 1" in (tmp_path / "cmp" / "comparison.md").read_text()
    assert (tmp_path / "cmp" / COMPARISON_FIGURE).read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("change, named", [({"seed": 8}, "seed 7 against 8"),
                                           ({"spec": DispersionSpec.from_mapping({"lift_scale": 0.9})}, "lift_scale")])
def test_campaigns_on_different_draws_are_refused_with_one_line(tmp_path, capsys, change, named):
    rows = [_row(i, True, 2.0, 0.0, 0.0) for i in range(FLIGHTS)]
    a = _campaign(tmp_path / "a", rows)
    b = _campaign(tmp_path / "b", rows, **change)
    assert main(["campaign", "compare", str(a), str(b)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "different draws" in err and named in err


def test_compare_of_a_folder_that_is_no_campaign_is_refused(tmp_path, capsys):
    assert main(["campaign", "compare", str(tmp_path / "none"), str(tmp_path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_summary_states_the_one_sided_bounds_and_the_three_sigma_claim():
    rows = [_row(i, True, 2.0, 0.0, 0.0) for i in range(900)] + [_row(900, True, 2.0, 40.0, 0.0)]
    summary = summarize(rows_table(rows), 10.0, 901, False)
    assert summary["success_lower_90"] == pytest.approx(lower_bound(901, 901, 0.90))
    assert summary["success_lower_95"] == pytest.approx(lower_bound(901, 901, 0.95))
    assert summary["box_rate"] == pytest.approx(900 / 901)
    assert summary["box_lower_90"] == pytest.approx(lower_bound(900, 901, 0.90))
    claim = summary["three_sigma_claim"]
    assert claim["success_shown"] and not claim["box_shown"]  # 901/901 shows it; 900/901 would need 1,440
    assert claim["flights_needed"]["0"] == 852


def test_the_runway_summary_splits_the_misses_by_the_guidance_s_flag_and_the_runway_s_axes():
    # Four targets in reach missed by 100 .. 400 ft short, one flagged out of reach and missed 30,000 ft left.
    rows = []
    for i, (along_ft, left_ft, reachable) in enumerate([(-100.0, 0.0, True), (-200.0, 0.0, True), (-300.0, 0.0, True),
                                                        (-400.0, 0.0, True), (0.0, 30000.0, False)]):
        row = _row(i, True, 2.0, 0.0, 0.0)
        row.update(target_downrange_ft=1.0e5, target_crossrange_ft=0.0, target_heading_deg=0.0,
                   target_miss_ft=math.hypot(along_ft, left_ft), target_miss_along_ft=along_ft,
                   target_miss_left_ft=left_ft, heading_error_deg=1.0, target_reachable=reachable)
        rows.append(row)
    runway = summarize(rows_table(rows), 10.0, 5, False)["runway"]
    assert runway["target_miss_in_reach_ft"]["p50"] == pytest.approx(250.0)
    assert runway["target_miss_in_reach_ft"]["p99"] < 400.0 < runway["target_miss_ft"]["p99"]
    # None of the four in reach over 1,000 ft, but four flights show no p99: 230 without a miss over it would.
    claim = runway["in_reach_claim"]
    assert (claim["flights"], claim["over"], claim["shown"], claim["flights_needed"]) == (4, 0, False, 230)
    assert claim["over_upper"] == pytest.approx(1.0 - 0.1 ** 0.25)
    assert runway["target_miss_along_ft"]["p50"] == pytest.approx(-200.0)
    assert runway["target_miss_left_abs_ft"]["p50"] == 0.0 and runway["target_miss_left_abs_ft"]["p95"] > 20000.0
    assert (runway["flagged_unreachable"], runway["flagged_and_missed"], runway["missed_unflagged"]) == (1, 1, 0)
    assert runway["perfect_knowledge"] is None   # no flight with the reference


def test_the_runway_summary_says_which_drawn_quantity_moves_the_miss():
    # Eight flights: the miss rises with the wind-profile error's sigma, falls with the lift factor less
    # steadily, and the drag factor is the same on every flight (not a driver).
    rows = []
    for i in range(8):
        row = _row(i, True, 2.0, 0.0, 0.0)
        row.update(target_downrange_ft=1.0e5, target_crossrange_ft=0.0, target_heading_deg=0.0,
                   target_miss_ft=100.0 * (i + 1), target_miss_along_ft=-100.0, target_miss_left_ft=0.0,
                   heading_error_deg=1.0, target_reachable=i != 7, wind_noise_sigma_fps=2.5 * i, drag_scale=1.0,
                   lift_scale=1.0 - 0.01 * (i % 4))
        rows.append(row)
    summary = summarize(rows_table(rows), 10.0, 8, False)
    drivers = summary["runway"]["miss_drivers"]
    assert [c["quantity"] for c in drivers["correlations"]] == ["wind_noise_sigma_fps", "lift_scale"]
    assert drivers["correlations"][0]["spearman"] == pytest.approx(1.0)
    assert drivers["correlations"][1]["spearman"] < 0.0
    assert drivers["strongest"] == "wind_noise_sigma_fps" and [b["flights"] for b in drivers["quartiles"]] == [2] * 4
    assert drivers["quartiles"][0]["target_miss_ft"]["p50"] == pytest.approx(150.0)
    assert drivers["quartiles"][3]["target_miss_ft"]["p50"] == pytest.approx(750.0)
    # The targets in reach alone: flight 7 (800 ft) flagged out of it leaves flight 6 the top quartile's.
    assert drivers["quartiles"][3]["in_reach_flights"] == 1
    assert drivers["quartiles"][3]["target_miss_in_reach_ft"] == {"p50": 700.0, "p95": 700.0, "max": 700.0}
    assert drivers["quartiles"][0]["target_miss_in_reach_ft"]["max"] == pytest.approx(200.0)
    assert "what moves the miss (Spearman's rank correlation with it, of the drawn quantities): " \
        "wind_noise_sigma_fps +1.00, lift_scale" in summary_markdown(summary, "t")


def test_the_runway_summary_judges_the_out_of_reach_flag_against_perfect_knowledge():
    # The truth reaches targets 0-3 (its plans 50 ft off) and not 4 (30,000 ft); the guidance flags 3 and 4.
    rows = []
    for i, (miss_ft, flagged, truth_miss_ft) in enumerate([(100.0, False, 50.0), (200.0, False, 50.0),
                                                          (300.0, False, 50.0), (2000.0, True, 50.0),
                                                          (30000.0, True, 30000.0), (400.0, False, None)]):
        row = _row(i, True, 2.0, 0.0, 0.0)
        row.update(target_downrange_ft=1.0e5, target_crossrange_ft=0.0, target_heading_deg=0.0,
                   target_miss_ft=miss_ft, target_miss_along_ft=-miss_ft, target_miss_left_ft=0.0,
                   heading_error_deg=1.0, target_reachable=not flagged, perfect_knowledge_target_miss_ft=truth_miss_ft,
                   perfect_knowledge_target_reachable=None if truth_miss_ft is None else truth_miss_ft <= 500.0,
                   oracle_target_miss_ft=None if truth_miss_ft is None else 0.5 * miss_ft)
        rows.append(row)
    known = summarize(rows_table(rows), 10.0, 6, False)["runway"]["perfect_knowledge"]
    assert (known["flights"], known["reachable"], known["unreachable"]) == (5, 4, 1)
    assert (known["flagged_unreachable"], known["flagged_reachable"]) == (1, 1)
    assert known["target_miss_reachable_ft"]["p50"] == pytest.approx(250.0)
    assert known["oracle_target_miss_reachable_ft"]["p50"] == pytest.approx(125.0)
    assert "flagged out of reach by the guidance: 1 of the 1 unreachable and 1 of the 4 reachable" in \
        summary_markdown(summarize(rows_table(rows), 10.0, 6, False), "t")


def _head() -> str:
    """The commit of this checkout."""
    return subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()


def test_a_campaign_records_the_commit_it_was_flown_with_and_compare_names_both(before_after, tmp_path):
    a, b = before_after
    head = _head()
    assert campaign_code(a)["commit"] == head and isinstance(campaign_code(a)["modified"], bool)
    recorded = json.loads((b / "campaign.json").read_text())
    recorded["code"] = {"commit": "0123456789abcdef0123456789abcdef01234567", "modified": True}
    (b / "campaign.json").write_text(json.dumps(recorded))
    summary = compare_campaigns(a, b)
    assert summary["code_b"] == recorded["code"]
    assert f"- code (A -> B): {head[:7]}" in comparison_markdown(summary)
    assert "-> 0123456 with changes" in comparison_markdown(summary)
    del recorded["code"]   # a campaign flown before campaign.json recorded its code
    (b / "campaign.json").write_text(json.dumps(recorded))
    assert comparison_markdown(compare_campaigns(a, b)).count("-> unknown") == 1


def test_a_resume_is_told_when_the_code_is_not_the_campaign_s(before_after):
    a, _ = before_after
    recorded = json.loads((a / "campaign.json").read_text())
    # Flown by this checkout just now: the same code, unless its files differ from their commit (then no one can tell).
    assert (code_change(a) is None) == (not recorded["code"]["modified"])
    recorded["code"] = {"commit": "0123456789abcdef0123456789abcdef01234567", "modified": False}
    (a / "campaign.json").write_text(json.dumps(recorded))
    head = _head()
    assert code_change(a).startswith(f"the campaign in {a} was started with commit 0123456 and goes on with "
                                     f"{head[:7]}")


def test_the_in_reach_miss_claim_is_shown_by_enough_flights_within_it():
    # 300 flights within 1,000 ft: their share over it is at most 1 - 0.1^(1/300) = 0.77 % at 90 %: shown.
    claim = _miss_claim(np.full(300, 999.0))
    assert claim["shown"] and claim["over"] == 0 and claim["over_upper"] == pytest.approx(1.0 - 0.1 ** (1 / 300))
    one_over = _miss_claim(np.append(np.full(299, 999.0), 1001.0))
    assert not one_over["shown"] and one_over["flights_needed"] == 388
