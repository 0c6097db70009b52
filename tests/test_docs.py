"""The API reference builds without a warning, and every example in it runs."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

API = Path(__file__).resolve().parents[1] / "docs" / "api"
PAGES = sorted(API.glob("*.rst"))


def test_api_reference_builds_with_warnings_as_errors(tmp_path):
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                          "html", str(API), str(tmp_path / "html")], capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr
    html = (tmp_path / "html" / "simulate.html").read_text()
    assert "simulate_metrics" in html and "raise_on_failure" in html
    for page in ("metrics", "plotting", "models", "controllers", "studies", "scenarios"):
        assert (tmp_path / "html" / f"{page}.html").is_file()


def _examples(page: Path) -> list[str]:
    text = page.read_text()
    blocks = re.findall(r"\.\. code-block:: python\n\n((?:   .*\n|\n)+)", text)
    return ["\n".join(ln[3:] for ln in b.splitlines()) for b in blocks]


@pytest.mark.parametrize("page", [p for p in PAGES if _examples(p)], ids=lambda p: p.stem)
def test_every_page_has_an_example_that_runs(page, tmp_path, monkeypatch):
    """Each example states what it shows as ``assert`` lines (shapes, values, files), so
    running it checks the page's claims, not only that the code runs."""
    monkeypatch.chdir(tmp_path)
    for code in _examples(page):
        assert re.search(r"^assert ", code, re.M), f"{page.name}: an example without a check"
        exec(compile(code, str(page), "exec"), {})


def test_every_page_but_the_index_has_an_example():
    assert all(_examples(p) for p in PAGES)
