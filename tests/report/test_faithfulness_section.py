"""The report's Faithfulness section (report/faithfulness.py) from a record the code measured and saved:
its numbers are the record's, a missing record gives the line on how to make one, a damaged one is
one error line naming it (and nothing is overwritten)."""

from __future__ import annotations

import importlib.util
import json
import shutil

import pandas as pd
import pytest
from typer.testing import CliRunner

from gymlab.errors import GymlabError
from gymlab.faithfulness import record as faithfulness
from gymlab.faithfulness import validate
from gymlab.report.build import write_report
from gymlab.report.render import number
from gymlab.store import files as _io

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

HAS_TORCH = importlib.util.find_spec("torch") is not None


@pytest.fixture(scope="module")
def record_path(tmp_path_factory, folders):
    """A record measured by the code: the optimizer check, two parity cases (with torch), and a validation
    of two saved folders compared as `gymlab validate` compares its sides."""
    out = tmp_path_factory.mktemp("faithful")
    ours = folders[("dqn", "Acrobot-v1")]
    theirs = shutil.copytree(ours, out / "pytorch")  # the other side: its first 3 runs, 10 steps shorter
    records = pd.read_parquet(ours / "records.parquet")
    shifted = records[records["run"] < 3].assign(length=lambda r: r["length"] - 10)
    shifted.to_parquet(theirs / "records.parquet")
    folder = out / "validation" / "dqn-Acrobot-v1"
    folder.mkdir(parents=True)
    _io.write_json(folder / "validation.json", validate.compare_folders(ours, theirs, other="pytorch"))
    record = faithfulness.measure(faithfulness.collect_validations(out), parity=False)
    if HAS_TORCH:
        from gymlab.faithfulness import parity

        record["parity"] = faithfulness.measure_parity([parity.dqn_cases()[0], parity.reinforce_cases()[0]])
    return faithfulness.write(_io.json_safe(record), out)


def test_the_section_shows_the_records_numbers(record_path, folders, tmp_path):
    record = json.loads(record_path.read_text())
    md_path, _ = write_report([folders[("dqn", "Acrobot-v1")]], tmp_path, faithfulness=record_path)
    md = md_path.read_text()
    section = md[md.index("## Faithfulness"):md.index("## Figures")]
    for row in record["optimizers"]["options"]:
        assert f"| {row['option']} | {row['setting']} | {row['max_abs_error']:.1e} | yes |" in section
    v, = record["validations"]
    assert v["algo"] == "dqn" and v["sides"]["pytorch"]["runs"] == 3
    verdict = "agree" if v["agree"] else "differ"
    assert f"| {number(v['p_converged'], 3)} | {number(v['p_mean_length_all'], 3)} | {verdict} |" in section
    assert f"{number(v['sides']['compiled']['converged']['mean'], 1)} [" in section and "| 4 / 3 |" in section
    if HAS_TORCH:
        for case in record["parity"]["cases"]:
            assert f"{case['max_abs_diff']:.1e} ({case['case']})" in section
            assert case["passed"] and case["max_abs_diff"] <= 1e-5
    else:
        assert "Not measured: torch not installed" in section
    summary = json.loads((tmp_path / "summary.json").read_text())["faithfulness"]
    assert summary["optimizers_passed"] is True and summary["validations"][0]["agree"] == v["agree"]
    assert "Faithfulness to the study" in (tmp_path / "report.html").read_text()


def test_a_failed_check_is_reported_as_failed(record_path, folders, tmp_path):
    record = json.loads(record_path.read_text())
    record["optimizers"]["options"][0] |= {"max_abs_error": 3.2e-3, "passed": False}
    bad = tmp_path / "faithfulness.json"
    bad.write_text(json.dumps(record))
    md = write_report([folders[("dqn", "Acrobot-v1")]], tmp_path / "r", faithfulness=bad)[0].read_text()
    name = record["optimizers"]["options"][0]["option"]
    assert f"1 of 20 options exceed 1e-06: {name}" in md and "| 3.2e-03 | no |" in md


def test_no_record_gives_the_line_on_how_to_make_one(folders, tmp_path):
    md = write_report([folders[("dqn", "Acrobot-v1")]], tmp_path, faithfulness=tmp_path / "faithfulness.json")[0]
    text = md.read_text()
    assert "No faithfulness record (faithfulness.json): `gymlab faithfulness --out DIR`" in text
    assert "## Faithfulness" not in write_report([folders[("dqn", "Acrobot-v1")]], tmp_path / "plain")[0].read_text()


def _damaged(record_path, tmp_path, kind: str):
    record = json.loads(record_path.read_text())
    if kind == "not-json":
        text = "{\"optimizers\": "
    elif kind == "truncated":
        text = record_path.read_text()[:200]
    elif kind == "no-optimizers":
        text = json.dumps({k: v for k, v in record.items() if k != "optimizers"})
    elif kind == "error-is-text":
        record["optimizers"]["options"][0]["max_abs_error"] = "small"
        text = json.dumps(record)
    elif kind == "passed-is-text":
        record["optimizers"]["options"][0]["passed"] = "yes"
        text = json.dumps(record)
    elif kind == "a-list":
        text = json.dumps([record])
    elif kind == "bad-parity-status":
        record["parity"]["status"] = "maybe"
        text = json.dumps(record)
    else:  # a validation without its other side
        record["validations"][0]["sides"].pop("pytorch")
        text = json.dumps(record)
    path = tmp_path / "faithfulness.json"
    path.write_text(text)
    return path


KINDS = ["not-json", "truncated", "no-optimizers", "error-is-text", "passed-is-text", "a-list", "bad-parity-status",
         "validation-side"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_record_is_one_error_line_and_writes_nothing(record_path, folders, tmp_path, kind):
    bad = _damaged(record_path, tmp_path, kind)
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.md").write_text("the earlier report")
    with pytest.raises(GymlabError) as err:
        write_report([folders[("dqn", "Acrobot-v1")]], out, faithfulness=bad)
    assert str(bad) in str(err.value) and len(str(err.value).splitlines()) == 1
    assert (out / "report.md").read_text() == "the earlier report" and not (out / "figures").exists()


def test_the_report_command_takes_a_record(record_path, folders, tmp_path):
    from gymlab.cli import app

    runner, good = CliRunner(), folders[("dqn", "Acrobot-v1")]
    res = runner.invoke(app, ["report", str(good), "--out", str(tmp_path / "a"), "--faithfulness", str(record_path)])
    assert res.exit_code == 0, res.output
    assert "## Faithfulness" in (tmp_path / "a" / "report.md").read_text()
    for bad in (tmp_path / "nowhere.json", _damaged(record_path, tmp_path, "not-json")):
        res = runner.invoke(app, ["report", str(good), "--out", str(tmp_path / "b"), "--faithfulness", str(bad)])
        lines = [line for line in res.output.splitlines() if line.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and str(bad) in lines[0]
