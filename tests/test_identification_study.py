"""The identification study on the plant FMU: order scan, validated model, wrong order, re-convergence."""

from __future__ import annotations

import pytest

from cosim.studies.identification import identify


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return identify("identification", tmp_path_factory.mktemp("identification"), progress=False)


def test_the_chosen_model_passes_ncc_and_zc_and_a_low_order_fails(study):
    assert 4 <= study.scan.chosen <= 8
    assert study.best.validation.passed, study.best
    assert study.best.model.order.na == study.scan.chosen
    assert not study.wrong_order.validation.passed
    assert abs(study.best.model.poles()).max() == pytest.approx(1.0, abs=0.01)


def test_the_estimate_reconverges_after_the_load_friction_doubles(study):
    r = study.reconvergence
    assert r.after < 0.8 * r.before  # more friction, slower brush
    assert r.samples is not None and r.samples < 4000, r


def test_the_study_writes_its_tables_plots_and_report(study):
    names = {f.name for f in study.files}
    assert {"identification.csv", "order_scan.csv", "order_scan.png", "model_pool.csv", "estimates.png",
            "model.md"} <= names
    report = next(f for f in study.files if f.name == "model.md").read_text()
    assert "| NCC |" in report and "| ZC test |" in report and "Re-convergence" in report
