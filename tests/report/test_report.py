"""The report from small synthetic folders: numbers beside the study's, honest verdicts, self-contained HTML."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys

import pytest

from gymlab.report.build import write_report
from gymlab.report.study import RESULTS, setup_differences, study_verdict

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds


@pytest.fixture(scope="module")
def report(folders, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    md, page = write_report(list(folders.values()), out, command="gymlab reproduce --out results")
    return md.read_text(), page.read_text(), json.loads((out / "summary.json").read_text())


def test_markdown_has_every_study_number_and_verdict(report, folders):
    md, _, summary = report
    for (algo, env), ref in RESULTS.items():
        assert str(ref.converged_mean) in md
    for exp in summary["experiments"]:
        c = exp["converged"]
        ref = RESULTS[(exp["algo"], exp["env"])].converged_mean
        word = "reproduced" if c["ci_low"] <= ref <= c["ci_high"] else "not reproduced"
        assert re.search(rf"\({exp['folder'].rsplit('/', 1)[1]}\): {word}:", md)
    assert "gymlab reproduce --out results" in md
    # a folder without "numerics" in its metadata.json predates gymlab 0.4: XLA's defaults, "fast"
    assert "| 12.5 | 3.2 | complete | test cpu, 2 cores, jax cpu x2 | fast | gymlab 0.1.0, jax 0.10.2" in md
    assert "excluded from every number: runs 3" in md  # the non-finite Acrobot REINFORCE run


def test_conclusion_test_is_reported_per_env(report):
    md, _, summary = report
    tests = {t["env"]: t for t in summary["conclusion_tests"]}
    assert set(tests) == {"CartPole-v0", "Acrobot-v1"}
    for t in tests.values():  # synthetic DQN learns faster in every run
        assert t["verdict"] == "supported" and t["episodes_to_solve"]["prob_fewer"] == 1.0
    assert "DQN solves in fewer episodes" in md


def test_html_is_self_contained(report):
    _, page, _ = report
    assert "<link" not in page and "<script" not in page and "url(" not in page
    sources = re.findall(r'src="([^"]*)"', page)
    assert len(sources) == 6 and all(s.startswith("data:image/png;base64,") for s in sources)


def test_verdict_wording():
    def summary(low, high):
        return {"converged": {"n": 20, "mean": (low + high) / 2, "std": 1.0, "ci_low": low, "ci_high": high}}

    assert study_verdict(summary(196.0, 199.0), 197.564)[1].startswith("reproduced: the study's 197.564")
    assert study_verdict(summary(150.0, 160.0), 197.564)[1].startswith("not reproduced: gymlab measured 155.00")
    assert study_verdict({"converged": {"n": 1, "ci_low": None, "ci_high": None}}, 197.564)[0] == "—"


def test_ablation_names_the_variant_whose_ci_has_the_study_number(folders, make_folder, constant, tmp_path):
    base = folders[("reinforce", "CartPole-v0")]
    study = RESULTS["reinforce", "CartPole-v0"].values
    near = make_folder(tmp_path / "near", "reinforce", "CartPole-v0", agent=study | {"lr_policy": 2e-3},
                       preset="study", records=constant([196, 197, 198, 199], episodes=150))  # base's runs/episodes
    far = make_folder(tmp_path / "far", "reinforce", "CartPole-v0", agent=study | {"lr_policy": 1e-2},
                      preset="study", records=constant([120, 130, 125, 128], episodes=150))
    md, page = write_report([base], tmp_path / "with", ablation_dirs=[near, ("too fast", far)])
    text = md.read_text()
    assert "lies inside the 95% CI of: lr_policy=0.002." in text
    assert "| too fast | far |" in text and "| baseline (study preset) |" in text
    assert page.read_text().count("data:image/png;base64,") == 2
    md, _ = write_report([base], tmp_path / "without", ablation_dirs=[far])
    assert "none does" in md.read_text()
    assert "No command was recorded" in md.read_text()


def test_report_reads_saved_results_only(folders, tmp_path):
    """In a fresh interpreter, writing a report never imports agent code."""
    code = ("import sys; from gymlab.report.build import write_report; "
            f"write_report([{str(folders[('dqn', 'CartPole-v0')])!r}], {str(tmp_path)!r}); "
            "print(any(m.startswith('gymlab.agents') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "False"


def test_a_folder_of_another_setup_is_described_by_its_config_and_not_called_a_reproduction(make_folder, constant,
                                                                                               tmp_path):
    study = RESULTS["dqn", "CartPole-v0"].values
    tuned = make_folder(tmp_path / "tuned", "dqn", "CartPole-v0", preset="tuned", records=constant([197, 199, 200]),
                        agent=study | {"lr": 0.00117622, "hidden": [128, 128]})
    changed = make_folder(tmp_path / "changed", "dqn", "CartPole-v0", preset="study", records=constant([197, 199, 200]),
                          agent=study | {"gamma": 0.99})
    md = write_report([tuned, changed], tmp_path / "out")[0].read_text()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [e["reproduction"] for e in summary["experiments"]] == [False, False]
    assert "reproduced:" not in md  # the study's 198.7285 lies inside both CIs, and neither is the study's setup
    assert ("DQN on CartPole-v0 (tuned): not a reproduction (preset tuned; lr, hidden differ from the study's): "
            "the study's 198.7285 lies inside gymlab's 95% CI") in md
    assert "Setup (its config.yaml): preset tuned, 3 runs x 120 episodes; lr = 0.00117622," in md
    assert "hidden = (128, 128). The study's (4.3, Figure 6): lr = 1e-4" in md
    assert "(changed): not a reproduction (gamma differs from the study's)" in md
    assert "| tuned | preset tuned: lr, hidden differ |" in md


def test_the_study_setup_is_the_study_presets():
    from gymlab.configs.presets import get_preset

    for (algo, env), ref in RESULTS.items():
        agent = dataclasses.asdict(get_preset(algo, env, "study"))
        assert setup_differences({"preset": "study", "agent": agent}, ref) == {}
        assert setup_differences({"preset": "study", "agent": agent | {"gamma": 0.99}}, ref) == {"gamma": (0.99, 1.0)}
