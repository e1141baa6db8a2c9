"""Suite-wide fixtures: the board firmware's host builds (tests/firmware, tests/deploy), with the Debian
toolchain installed if missing."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "tools"))
import firmware_tools as ft  # noqa: E402


@pytest.fixture(scope="session")
def firmware(tmp_path_factory):
    """{'host': lp_host, 'rv32': lp_vectors.elf}, built from firmware/ with Debian's gcc and cross gcc.

    Installs gcc-riscv64-unknown-elf, picolibc-riscv64-unknown-elf and qemu-user with apt-get
    when they are missing; skips (saying why) only where apt itself is unavailable.
    """
    try:
        ft.ensure_toolchain()
    except ft.ToolchainUnavailable as exc:
        pytest.skip(f"firmware toolchain cannot be installed here: {exc}")
    return ft.build(tmp_path_factory.mktemp("firmware-build"))
