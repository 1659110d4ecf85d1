"""The README's Python example runs as written (the other blocks are run by their own tests)."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_ride_example_runs_and_prints_finite_numbers(tmp_path):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- ride-example -->\n```python\n(.*?)```\n<!-- /ride-example -->", text, re.S)
    assert block, "README.md has no ride-example block"
    script = tmp_path / "ride.py"
    script.write_text(block.group(1), encoding="utf-8")
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    numbers = [float(x) for line in res.stdout.split() for x in [line] if re.fullmatch(r"[-+0-9.e]+", x)]
    assert len(numbers) >= 6 and all(n == n and abs(n) < float("inf") for n in numbers)


def test_the_gradient_example_runs_and_its_numbers_agree_with_the_designs(capsys):
    """Run in this process (the imports are already paid); J is checked against the LQR design's own J."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- gradient-example -->\n```python\n(.*?)```\n<!-- /gradient-example -->", text, re.S)
    assert block, "README.md has no gradient-example block"
    ns: dict = {}
    exec(compile(block.group(1), "README.md:gradient-example", "exec"), ns)
    av, p, w, W = ns["av"], ns["p"], ns["w"], ns["W"]
    assert abs(ns["J"] / av.lqr_design("absorber", **p, **w).J(W=W) - 1) < 1e-10
    assert ns["dJ"].shape == (3,) and ns["dvar"].shape == (2, 1)
    best = ns["best"]
    assert best.fun[best.best] < best.fun0[best.best] and best.converged[best.best]
    assert capsys.readouterr().out.strip()
