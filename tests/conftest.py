import os
import sys
from pathlib import Path

# Child processes fork; numba's OpenMP layer does not survive a fork.
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")
sys.path.insert(0, str(Path(__file__).resolve().parent))
