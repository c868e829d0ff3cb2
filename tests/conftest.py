import pathlib
import sys

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))

import os  # noqa: E402
import tempfile  # noqa: E402

# The tests' caches (the convex decompositions of simulated objects) in a folder of their
# own, never the user's ~/.cache; the commands the tests start inherit it.
if "CAGEGRASP_CACHE_DIR" not in os.environ:  # the controller's; xdist's workers inherit it
    import atexit
    import shutil

    _CACHE = tempfile.mkdtemp(prefix="cagegrasp-test-cache-")
    os.environ["CAGEGRASP_CACHE_DIR"] = _CACHE
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)  # no folder left per run
