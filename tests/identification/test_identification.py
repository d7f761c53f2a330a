"""rne.identification's guide page: its identification example runs as written."""

import pytest


def test_docs_identification_example():
    """The identification page's first example runs as written."""
    pytest.importorskip("cvxpy")
    pytest.importorskip("pinocchio")
    from pathlib import Path

    section = (Path(__file__).resolve().parents[2] / "docs" / "guide" / "identification.md").read_text()
    code = section[section.index("```python") + len("```python"):]
    code = code[:code.index("```")]
    assert 8 <= len(code.strip().splitlines()) <= 12
    exec(compile(code, "docs/guide/identification.md", "exec"), {})
