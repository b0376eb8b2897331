import sys
from pathlib import Path

# Make the tests' helper modules (reference implementations) importable.
sys.path.insert(0, str(Path(__file__).parent))
