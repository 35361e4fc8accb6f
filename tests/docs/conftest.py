"""The docs tests share doc_examples.py (the pages' code blocks and how they run)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
