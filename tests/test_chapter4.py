"""`mmpc reproduce chapter4`: Table 4.2 from Table 4.1 by the corrected eq. 4.11, the plan, the runs."""

from __future__ import annotations

import json

import pytest

from mmpc.app.reports.chapter4 import chapter4_report, plan_table, table_4_2


def test_table_4_2_is_eq_4_11_of_table_4_1_to_the_printed_digits():
    for row in table_4_2():
        assert row["h"] == pytest.approx(row["h_printed"], abs=2e-4)
        assert row["rho"] == pytest.approx(row["rho_printed"], abs=2e-4)


def test_plan_table_has_the_correct_and_the_printed_standoff_point():
    p = plan_table()
    assert p["M"] == pytest.approx([29.4907, 49.1394], abs=1e-4)
    assert p["M_literal_eq_4_14"][1] == pytest.approx(p["M_printed"][1], abs=1e-4)


def test_report_runs_short():
    data = json.loads(chapter4_report(True, duration=2.0))
    assert len(data["runs"]) == 3
    assert data["base_gains"]["kp"] == pytest.approx(81.0, abs=0.01)
    assert "Chapter 4" in chapter4_report(False, duration=1.0)
