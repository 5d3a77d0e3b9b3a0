"""The README's Python tour runs as written: its fenced python blocks, in order, in one
namespace (in a temporary folder, where it writes its files)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_python_tour_runs(tmp_path, monkeypatch, capsys):
    blocks = python_blocks(README.read_text(encoding="utf-8"))
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__readme__"}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "(200, 4) (199, 2) (199, 2, 4)"
    assert float(out[-1]) < 1.0 + 1e-9  # SEDS reached the target ball
    assert (tmp_path / "motion.html").stat().st_size > 1_000_000  # Talos's meshes inline
    ns = namespace
    assert ns["mean"].shape == (100, 2) and ns["cov"].shape == (100, 2, 2)
    assert ns["g_cov"].shape == (50, 50) and ns["y"].shape == (1000, 2)
    assert abs(ns["u"]).max() <= 500.0 + 1e-6  # the MPC kept its bounds
