import sys
from pathlib import Path

# The accurate reference integration and its stored numbers (tests/reference/)
# are test code, not product code.
sys.path.insert(0, str(Path(__file__).parents[1] / "reference"))
