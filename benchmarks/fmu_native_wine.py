"""Run the native FMU's C test driver built for linux64 and for win64 (under Wine).

The driver (``src/lvsim/fmu/native/lvsim_test.c``) calls the FMI 2.0 functions
of the native FMU's sources directly: a 200 s height history with valve
switching, state save/restore/serialisation and malformed input. Built here
with ``zig cc`` for ``x86_64-linux-gnu`` and ``x86_64-windows-gnu`` with the
FMU's own compiler flags, it runs natively and under ``wine64`` (when
installed), and the outputs after the history are compared.

    python benchmarks/fmu_native_wine.py        # writes benchmarks/fmu_native_wine_results.md

Results are for this machine; nothing here runs in the test suite.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from lvsim.fmu.native_build import _CFLAGS, _LIBRARY, NATIVE_DIR, _zig_command

HERE = Path(__file__).resolve().parent
TARGETS = {"linux64": "x86_64-linux-gnu.2.17", "win64": "x86_64-windows-gnu"}


def build_driver(platform: str, out_dir: Path) -> Path:
    """The test driver for one platform, compiled with the FMU library's flags."""
    target = TARGETS[platform]
    exe = out_dir / ("lvsim_test" + (".exe" if platform == "win64" else ""))
    flags = [f for f in _CFLAGS if f != "-fvisibility=hidden"]
    cmd = [*_zig_command(), "-target", target, *flags, str(NATIVE_DIR / "lvsim_test.c")]
    cmd += [str(NATIVE_DIR / name) for name in _LIBRARY]
    cmd += ["-I", str(NATIVE_DIR), "-o", str(exe)]
    if platform == "linux64":
        cmd.append("-lm")
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def run_driver(platform: str, exe: Path) -> tuple[int, str]:
    """Exit status and standard output of the driver (win64 through wine64)."""
    if platform == "win64":
        wine = shutil.which("wine64") or "/usr/lib/wine/wine64"
        if not Path(wine).exists():
            return -1, ""
        env = dict(os.environ, WINEDEBUG="-all")
        env.setdefault("WINEPREFIX", str(Path(tempfile.gettempdir()) / "lvsim-wineprefix"))
        cmd = [wine, str(exe)]
    else:
        env, cmd = None, [str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    return proc.returncode, proc.stdout.replace("\r", "")


def _outputs(stdout: str) -> list[float]:
    line = next(ln for ln in stdout.splitlines() if ln.startswith("outputs:"))
    return [float.fromhex(x) for x in line.split()[1:]]


def main() -> int:
    lines = ["# The native FMU's test driver on linux64 and win64 (Wine)", ""]
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        for platform in TARGETS:
            folder = Path(tmp) / platform
            folder.mkdir()
            code, out = run_driver(platform, build_driver(platform, folder))
            results[platform] = (code, out)
            summary = next((ln for ln in out.splitlines() if ln.startswith("lvsim_test:")), "")
            ran = "not run (no wine64)" if code == -1 else f"exit {code}, {summary}"
            lines.append(f"- {platform} ({TARGETS[platform]}): {ran}")
        if all(code == 0 for code, _ in results.values()):
            a, b = (_outputs(results[p][1]) for p in TARGETS)
            rel = max(abs(x - y) / max(abs(x), abs(y), 1e-300) for x, y in zip(a, b, strict=True))
            same = sum(x == y for x, y in zip(a, b, strict=True))
            lines.append(
                f"- outputs after the 200 s history: {same} of {len(a)} bit-identical, the "
                f"largest relative difference {rel:.1e} (the platforms' libm differ in the "
                "last bits of exp/log/pow)"
            )
    text = "\n".join(lines) + "\n"
    (HERE / "fmu_native_wine_results.md").write_text(text, encoding="utf-8")
    sys.stdout.write(text)
    return 0 if all(code in (0, -1) for code, _ in results.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
