"""Write the bad-input table of docs/robustness.md from the rows of tests/cli/test_bad_input.py.

    .venv/bin/python tools/robustness_table.py

Replaces the text between the table's begin and end markers (the rest of the document is
hand-written); the test ``test_the_table_in_the_docs_is_current`` fails until this is run
after a row changes.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "robustness.md"


def _rows_module():
    if str(REPO) not in sys.path:  # the rows import the test helpers of tests/io
        sys.path.insert(0, str(REPO))
    spec = importlib.util.spec_from_file_location("test_bad_input", REPO / "tests" / "cli" / "test_bad_input.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def main() -> None:
    rows = _rows_module()
    text = DOC.read_text(encoding="utf-8")
    begin, end = text.find(rows.TABLE_BEGIN), text.find(rows.TABLE_END)
    if begin < 0 or end < begin:
        sys.exit(f"{DOC}: the table markers are missing:\n{rows.TABLE_BEGIN}\n{rows.TABLE_END}")
    DOC.write_text(text[:begin] + rows.markdown_table() + text[end + len(rows.TABLE_END) :], encoding="utf-8")
    print(f"wrote {len(rows.ROWS)} rows into {DOC.relative_to(REPO)}")


if __name__ == "__main__":
    main()
