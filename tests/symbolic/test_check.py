"""The check of the printed paper: the known errata, exactly; altered transcriptions;
determinism."""

import dataclasses
import re

import pytest

from labkit.errors import ConfigurationError
from labkit.symbolic import check
from labkit.symbolic.check import check_item, check_paper, summary
from labkit.symbolic.printed import PRINTED, altered, by_key

#: The misprints of eqs. 1-26 that the derivation exposes (checked by hand against the paper).
KNOWN_ERRATA = {
    "6:r12": "-s1*c4*c6 should be -c4*c6",
    "11:phi = ...": "garbled",
    "11:sin(phi - theta1)": "garbled",
    "15:line before (15), left 1": "-d2*c2 should be -d2*c3; d2 should be d3",
    "15:line before (15), left 2": "-c1*s23 should be -c1*px",
    "16:(3T4)^-1": "element (3,4): 0 should be -d4",
    "22:(0T4)^-1": "element (3,4): -(d2*s3 + d1*s23) should be -(d2*s3 + d1*s23 + d4)",
}


@pytest.fixture(scope="module")
def verdicts():
    return {v.key: v for v in check_paper()}


@pytest.mark.slow
def test_errata_are_exactly_the_known_set(verdicts):
    found = {k for k, v in verdicts.items() if v.status == "erratum"}
    assert found == set(KNOWN_ERRATA)


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(KNOWN_ERRATA))
def test_each_known_erratum_is_described(verdicts, key):
    assert verdicts[key].note.startswith(KNOWN_ERRATA[key])
    assert verdicts[key].corrected


@pytest.mark.slow
def test_corrections_hold_when_transcribed_back(verdicts):
    recs = by_key()
    for key, v in verdicts.items():
        if v.status != "erratum" or v.kind == "garbled":
            continue
        fixed = dataclasses.replace(recs[key], printed=v.corrected)
        assert check_item(fixed).status == "holds", key


@pytest.mark.slow
def test_every_record_has_a_verdict_and_only_definitions_or_prose_are_unverifiable(verdicts):
    assert len(verdicts) == len(PRINTED)
    for p in PRINTED:
        v = verdicts[p.key]
        assert v.eq == p.eq and v.printed == p.printed
        assert (v.status == "unverifiable") == (p.kind in ("definition", "prose") and not p.custom)
    assert set(p.eq for p in PRINTED) == {str(i) for i in range(1, 27)}


@pytest.mark.slow
def test_the_theta6_caveat_is_a_note_not_an_erratum(verdicts):
    v = verdicts["20:theta6"]
    assert v.status == "holds" and "sin(theta5) > 0" in v.note


def test_a_flipped_sign_is_an_erratum():
    recs = altered("6:r13", "+ s1*s4*s5", "- s1*s4*s5")
    v = check_item(by_key(recs)["6:r13"])
    assert v.status == "erratum"
    assert v.note == "-s1*s4*s5 should be s1*s4*s5"
    assert v.corrected == "r13 = c1*(c23*c4*s5 + s23*c5) + s1*s4*s5"


def test_a_wrong_index_is_an_erratum():
    recs = altered("17:line 2", "c1*r23", "c1*r22")
    v = check_item(by_key(recs)["17:line 2"])
    assert v.status == "erratum" and v.note == "-c1*r22 should be -c1*r23"


def test_a_wrong_matrix_element_is_an_erratum():
    recs = altered("3:3T4", "[0, 0, -1, -d4]", "[0, 0, -1, -d3]")
    v = check_item(by_key(recs)["3:3T4"])
    assert v.status == "erratum" and v.note == "element (2,4): -d3 should be -d4"


def test_a_wrong_angle_formula_and_a_wrong_flip_are_errata():
    recs = by_key(altered("18:theta4", "atan2(s1*r13 - c1*r23, ", "atan2(s1*r13 + c1*r23, "))
    assert check_item(recs["18:theta4"]).status == "erratum"
    recs = by_key(altered("25:wrist flip", "theta5_f = -theta5", "theta5_f = theta5"))
    assert check_item(recs["25:wrist flip"]).status == "erratum"
    recs = by_key(altered("13:theta3", "- atan2(d3, d4)", "- atan2(d4, d3)"))
    assert check_item(recs["13:theta3"]).status == "erratum"


@pytest.mark.slow
def test_an_altered_transcription_changes_only_its_own_verdict(verdicts):
    recs = altered("6:pz", "s2*d2", "s3*d2")
    new = {v.key: v.status for v in check_paper(recs)}
    changed = {k for k in new if new[k] != verdicts[k].status}
    assert changed == {"6:pz"}


@pytest.mark.slow
def test_verdicts_are_the_same_on_every_run(verdicts):
    check._env.cache_clear()
    again = check._check_all.__wrapped__(tuple(PRINTED))
    assert [v.to_dict() for v in again] == [verdicts[p.key].to_dict() for p in PRINTED]


@pytest.mark.slow
def test_summary_counts(verdicts):
    counts = summary(verdicts.values())
    assert counts["erratum"] == len(KNOWN_ERRATA)
    assert sum(counts.values()) == len(PRINTED)


def test_altered_reports_a_missing_key_or_text():
    with pytest.raises(
        ConfigurationError, match=r"no transcribed item '6:r99'.*items of eq\. 6: 6:r11, 6:r12"
    ):
        altered("6:r99", "x", "y")
    with pytest.raises(
        ConfigurationError, match=r"no transcribed item '99:x'.*valid keys: 1:T\(x,theta\)"
    ):
        altered("99:x", "x", "y")
    with pytest.raises(
        ConfigurationError,
        match="'not there' is not in the transcription of 6:r12: .*exactly as written",
    ):
        altered("6:r12", "not there", "y")


def test_by_key_rejects_duplicate_keys():
    with pytest.raises(
        ConfigurationError, match=r"duplicate transcription keys \['6:r12'\]: give each record"
    ):
        by_key(PRINTED + (by_key()["6:r12"],))


@pytest.mark.parametrize("name", ["r11", "r21", "r22", "r23", "r31", "r32", "r33", "px", "py"])
def test_any_changed_index_in_eq6_is_found(name):
    p = by_key()[f"6:{name}"]
    rhs = p.printed.split("=", 1)[1]
    # change the index of the last c_i or s_i to the next one (c4 -> c5, s6 -> s1)
    m = list(re.finditer(r"\b([cs])([1-6])\b", rhs))[-1]
    new_idx = str(int(m.group(2)) % 6 + 1)
    text = (
        p.printed.split("=", 1)[0] + "=" + rhs[: m.start()] + m.group(1) + new_idx + rhs[m.end() :]
    )
    v = check_item(dataclasses.replace(p, printed=text))
    assert v.status == "erratum"
    assert f"{m.group(1)}{new_idx}" in v.note.split(" should be ")[0]
    assert check_item(dataclasses.replace(p, printed=v.corrected)).status == "holds"


@pytest.mark.parametrize("records", [[1, 2], "abc", 7, [None]])
def test_check_paper_refuses_what_is_not_printed_records(records):
    from labkit.errors import ConfigurationError
    from labkit.symbolic.check import check_paper

    with pytest.raises(ConfigurationError, match="Printed records"):
        check_paper(records)


@pytest.mark.parametrize("verdicts", [None, 3, [1, 2], [{"status": "holds"}]])
def test_summary_refuses_what_is_not_verdicts(verdicts):
    from labkit.errors import ConfigurationError
    from labkit.symbolic.check import summary

    with pytest.raises(ConfigurationError, match="sequence of Verdict"):
        summary(verdicts)
