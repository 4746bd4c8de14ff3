import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # tests' own helpers (manufactured solutions)
sys.path.insert(0, str(HERE.parent))  # the studies package
