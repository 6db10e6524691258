import pytest

from wbc.exceptions import ConfigError
from wbc.sweeps import largest_bounded


def _rows(law, verdicts, **extra):
    return [
        {"law": law, "amplitude": a, "bounded": ok, "error": "", **extra} for a, ok in verdicts
    ]


def test_largest_bounded_is_the_end_of_the_bounded_prefix():
    table = [
        # bounded up to 0.03, an isolated bounded 0.05 above the failure does not count
        *_rows("default", [(0.05, True), (0.01, True), (0.03, True), (0.04, False), (0.02, True)]),
        # fails at once
        *_rows("classical", [(0.01, False), (0.02, False)]),
        # never fails; a run that raised is left out and counted
        *_rows("lemma2", [(0.01, True), (0.02, True)]),
        {"law": "lemma2", "amplitude": 0.03, "bounded": None, "error": "InfeasibleQP: x"},
    ]
    out = {e["law"]: e for e in largest_bounded(table, "amplitude", by=["law"])}
    assert out["default"]["largest_bounded"] == 0.03
    assert out["default"]["smallest_unbounded"] == 0.04
    assert out["default"]["n_values"] == 5
    assert out["classical"]["largest_bounded"] is None
    assert out["classical"]["smallest_unbounded"] == 0.01
    assert out["lemma2"] == {
        "law": "lemma2",
        "largest_bounded": 0.02,
        "smallest_unbounded": None,
        "n_values": 2,
        "n_runs": 2,
        "n_errors": 1,
    }


def test_a_value_is_bounded_only_if_every_sample_is():
    table = _rows("default", [(0.01, True), (0.01, True), (0.02, True), (0.02, False)])
    (entry,) = largest_bounded(table, "amplitude", by=["law"])
    assert entry["largest_bounded"] == 0.01 and entry["n_runs"] == 4


def test_groups_by_several_columns_and_no_groups():
    table = [
        *_rows("a", [(1, True), (2, False)], frequency=0.5),
        *_rows("a", [(1, True), (2, True)], frequency=1.0),
    ]
    out = largest_bounded(table, "amplitude", by=["law", "frequency"])
    assert [(e["frequency"], e["largest_bounded"]) for e in out] == [(0.5, 1), (1.0, 2)]
    (whole,) = largest_bounded(table, "amplitude")
    assert whole["largest_bounded"] == 1 and whole["n_runs"] == 4


def test_unknown_column_is_named():
    with pytest.raises(ConfigError, match="amp"):
        largest_bounded(_rows("a", [(1, True)]), "amp")
    with pytest.raises(ConfigError, match="lw"):
        largest_bounded(_rows("a", [(1, True)]), "amplitude", by=["lw"])


def test_accepts_a_dataframe():
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame(_rows("a", [(1, True), (2, False)]))
    assert largest_bounded(frame, "amplitude")[0]["largest_bounded"] == 1
