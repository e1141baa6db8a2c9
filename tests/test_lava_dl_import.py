"""Importing lava-dl through lava_proprio keeps its Prophesee warning off stdout, and nothing else."""

import io
import subprocess
import sys
from contextlib import redirect_stdout

import lava_proprio

WARNING = "Prophesee Dataset Toolbox could not be found"


def _stdout_of(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=300).stdout


def test_lava_dl_alone_prints_the_warning_and_through_lava_proprio_it_does_not():
    # the precondition: lava-dl itself prints it (if a release stops, the shim can go)
    assert WARNING in _stdout_of("import lava.lib.dl.slayer")
    out = _stdout_of("import lava_proprio\n"
                     "from lava_proprio.models import HybridSNN\n"
                     "HybridSNN(4, 2, hidden=(4, 4))\n"
                     "import lava.lib.dl.netx\n"
                     "print('built')")
    assert out == "built\n"


class _PrintingLoader:
    def create_module(self, spec):
        return None

    def exec_module(self, module):
        print("WARNING: Prophesee Dataset Toolbox could not be found!")
        print("         Only Prophesee DVS demo will not run properly.")
        print("         Please install it from https://github.com/prophesee-ai/prophesee-automotive-dataset-toolbox")
        print("something else the module says")
        module.ran = True


def test_only_the_three_warning_lines_are_dropped():
    loader = lava_proprio._QuietLoader(_PrintingLoader())
    module = type(sys)("fake")
    out = io.StringIO()
    with redirect_stdout(out):
        loader.exec_module(module)
    assert module.ran
    assert out.getvalue() == "something else the module says\n"


def test_the_finder_claims_only_lava_dls_prophesee_module():
    finder = lava_proprio._QuietProphesee()
    assert finder.find_spec("lava.lib.dl.slayer.block") is None
    assert finder.find_spec("numpy") is None
    assert any(isinstance(f, lava_proprio._QuietProphesee) for f in sys.meta_path)
