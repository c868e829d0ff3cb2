import pathlib
import sys

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))

import os  # noqa: E402
import tempfile  # noqa: E402

# The tests' caches (the convex decompositions of simulated objects) in a folder of their
# own, never the user's ~/.cache; the commands the tests start inherit it.
os.environ.setdefault("CAGEGRASP_CACHE_DIR", tempfile.mkdtemp(prefix="cagegrasp-test-cache-"))
