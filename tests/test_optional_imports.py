"""certroa and its command line import nothing from the optional ANDES bridge's dependency."""

import subprocess
import sys

CHECK = """
import sys
import certroa, certroa.cli, certroa.oracle, certroa.pipeline, certroa.interop, certroa.interop.andes
from certroa.cli import main
assert main(["info", "case1"]) == 0
bad = sorted(m for m in sys.modules if m == "andes" or m.startswith("andes."))
assert not bad, bad
"""


def test_certroa_and_cli_do_not_import_andes():
    out = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
