import json
import pathlib
import sys

import pytest

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))


@pytest.fixture(scope="session")
def paper_reference():
    return json.loads((HERE / "data" / "paper_reference.json").read_text())
