"""The board's spindle encoder (firmware/core) on the host and, counted, on rv32 (issue 17).

1. Host: ns per 1 ms encoder step of the C core (gcc -O2) for 4 and 16 sensors
   (best of several runs), against ``SpindleStream.step`` of lava_proprio for
   4 sensors measured in the same run (``ratio``: how much faster C is).
2. rv32 (rv32imafc, a 32-bit core with a single-precision FPU like the
   ESP32's, built with Debian's gcc-riscv64-unknown-elf and picolibc): the
   instructions of one step, counted under QEMU user mode (``-singlestep -d
   exec,nochain`` logs each executed instruction); the count of N1 steps is
   taken from that of N2 steps, so start-up is left out (default: steps
   100-600, half a second of a grasp-like ramp; the cost per step varies by
   about 10 % with the movement, as the Newton solve takes more iterations
   when the velocity changes).
3. The share of one 240 MHz ESP32 core the encoder needs, from that count and
   an assumed CPI (cycles per instruction, default 2: the LX6 is single-issue,
   its float divide and the libm calls of expf/logf take several cycles, and
   code runs from flash cache): ``insn * CPI / 240e3`` per 1 ms step. Target:
   under 20 % at 4 sensors. Printed last as ``device_load: X`` (fraction of a
   core, 4 sensors).

Run: ``.venv/bin/python benchmarks/device_encoder.py`` (installs the Debian
toolchain with apt-get if missing; ``--help`` for options).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "tools"))
import firmware_tools as ft  # noqa: E402

from lava_proprio.encoding import SpindleStream  # noqa: E402

ESP32_HZ = 240e6


def host_ns_per_step(program: Path, channels: int, steps: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        out = subprocess.run([str(program), "bench-time", str(steps), str(channels)],
                             capture_output=True, text=True, check=True).stdout
        best = min(best, float(out.split()[1]))
    return best


def python_ns_per_step(steps: int, repeats: int) -> float:
    cal = np.array([[0.0, 1.0]] * 4)
    readings = 0.5 + 0.3 * np.sin(np.arange(steps)[:, None] / 200.0 + np.arange(4))
    best = float("inf")
    for _ in range(repeats):
        s = SpindleStream(cal)
        s.reset(readings[0])
        s.step(readings[0])  # numba compile/cache load outside the timing
        t = time.perf_counter()
        for r in readings:
            s.step(r)
        best = min(best, (time.perf_counter() - t) / steps * 1e9)
    return best


def count_instructions(elf: Path, steps: int, channels: int) -> int:
    """Instructions qemu-riscv32 executes for ``bench steps channels`` (whole program)."""
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen([ft.QEMU, "-singlestep", "-d", "exec,nochain", "-D", f"/dev/fd/{write_fd}",
                             str(elf)], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            pass_fds=(write_fd,))
    os.close(write_fd)
    proc.stdin.write(f"bench {steps} {channels}\n".encode())
    proc.stdin.close()
    count = 0
    tail = b""
    with os.fdopen(read_fd, "rb", buffering=0) as log:
        while True:
            chunk = log.read(1 << 20)
            if not chunk:
                break
            chunk = tail + chunk
            count += chunk.count(b"Trace ")
            tail = chunk[-5:]
            count -= tail.count(b"Trace ")  # counted again with the next chunk
    count += tail.count(b"Trace ")
    if proc.wait() != 0:
        raise RuntimeError(f"qemu-riscv32 bench failed (exit {proc.returncode})")
    return count


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="host steps per timing run (default 20000)")
    ap.add_argument("--repeats", type=int, default=5, help="timing runs, best taken (default 5)")
    ap.add_argument("--qemu-steps", type=int, nargs=2, default=(100, 600), metavar=("N1", "N2"),
                    help="steps of the two counted rv32 runs (default 100 600)")
    ap.add_argument("--cpi", type=float, default=2.0, help="assumed ESP32 cycles per instruction (default 2)")
    args = ap.parse_args(argv)

    ft.ensure_toolchain()
    with tempfile.TemporaryDirectory(prefix="lp-fw-") as tmp:
        built = ft.build(Path(tmp))
        print(f"host: {os.uname().machine}, gcc -O2; steps of the C core (best of {args.repeats} x {args.steps})")
        c4 = host_ns_per_step(built["host"], 4, args.steps, args.repeats)
        c16 = host_ns_per_step(built["host"], 16, args.steps, args.repeats)
        py4 = python_ns_per_step(min(args.steps, 5000), args.repeats)
        print(f"  C core, 4 sensors:  {c4:9.0f} ns/step")
        print(f"  C core, 16 sensors: {c16:9.0f} ns/step")
        print(f"  lava_proprio SpindleStream.step, 4 sensors: {py4:9.0f} ns/step")
        print(f"ratio (SpindleStream / C core, 4 sensors): {py4 / c4:.1f}")
        n1, n2 = args.qemu_steps
        loads = {}
        for channels in (4, 16):
            i1 = count_instructions(built["rv32"], n1, channels)
            i2 = count_instructions(built["rv32"], n2, channels)
            per_step = (i2 - i1) / (n2 - n1)
            loads[channels] = per_step * args.cpi / (ESP32_HZ * 1e-3)
            print(f"rv32imafc under QEMU, {channels:2d} sensors: {per_step:9.0f} instructions/step "
                  f"-> at CPI {args.cpi:g} on 240 MHz: {100 * loads[channels]:.1f} % of a core")
    print(f"device_load: {loads[4]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
