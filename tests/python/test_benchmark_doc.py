"""The published benchmark is its JSON's: the generated block of docs/results/benchmark.md and
docs/results/benchmark/table.md are what wakesteer.evaluation.benchmark renders from
docs/results/benchmark/benchmark.json, and every verdict in it follows from its interval (ahead / behind only where the 95 % interval excludes 0)."""
import importlib.util
import json

from conftest import REPO_ROOT


RESULTS = REPO_ROOT / "docs" / "results"


def _benchmark_module():
    return importlib.import_module("wakesteer.evaluation.benchmark")


def test_summary_and_markdown_are_rendered_from_the_json():
    bm = _benchmark_module()
    report = json.loads((RESULTS / "benchmark" / "benchmark.json").read_text())
    assert bm.summary_block(report) in (RESULTS / "benchmark.md").read_text()
    assert (RESULTS / "benchmark" / "table.md").read_text() == bm.markdown(report)


def test_every_verdict_follows_from_its_interval():
    from wakesteer.evaluation.paired import verdict
    report = json.loads((RESULTS / "benchmark" / "benchmark.json").read_text())
    n = 0
    for sc in report["scenarios"].values():
        for pairs in sc["paired"].values():
            for p in pairs.values():
                assert p["verdict"] == verdict(p["mean"], p["ci95"], p["n"])
                n += 1
    assert n > 100
    prov = report["provenance"]
    assert prov["git_revision"] and prov["cpu_model"] and prov["date"] and prov["command"]
    assert all(len(v["sha256"]) == 64 for v in prov["policies"].values())
    for trained in report["protocol"]["training_fields"].values():
        assert set(report["protocol"]["test_fields"]).isdisjoint(trained)
