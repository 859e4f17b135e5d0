"""The notebooks as a reader on a code host sees them: committed with executed outputs that show figures, a SMOKE
switch in the first code cell, and no path of the machine that ran them.  (CI also executes them: --nbmake.)"""

import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_is_a_notebook_per_case_and_one_for_your_network():
    assert [p.stem for p in NOTEBOOKS] == ["00_quickstart", "01_case1", "02_case2", "03_case3", "04_your_network"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_stored_outputs(path):
    nb = json.loads(path.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    first = "".join(code[0]["source"])
    assert "SMOKE = " in first and "CERTROA_SMOKE" in first and "about" in first  # switch and full runtime
    assert all(c["execution_count"] is not None for c in code), "commit the notebook executed"
    outputs = [o for c in code for o in c["outputs"]]
    assert not [o for o in outputs if o["output_type"] == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "no figure in the stored outputs"
    text = json.dumps(outputs)
    assert not re.search(r"/(root|home|work|tmp|Users)/", text), "an absolute path of this machine in the outputs"
