"""The benchmark suite runs end to end on tiny cases (no timing is asserted)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_script_runs_quick(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = json.loads((tmp_path / "results.json").read_text())
    for part in ("machine", "default_case", "table3", "random", "start", "memory"):
        assert part in results
    d = results["default_case"]
    assert d["lvsim_steps"] > 0 and d["lvsim_rhs_evaluations"] > d["lvsim_steps"]
    assert d["agreement_percent"] < 1.0  # the peer and lvsim agree on the tiny case too
    assert "| default case" in (tmp_path / "results.md").read_text()
