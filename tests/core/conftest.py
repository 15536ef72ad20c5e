import sys
from pathlib import Path

# reference.py lives beside the tests; it is test code, not product code.
sys.path.insert(0, str(Path(__file__).parent))
