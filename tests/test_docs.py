"""The README, the docs and the changelog as a newcomer reads them: the docs state the code as it is
(history lives in dated records under docs/results/), the README stays a short guide whose test
command is CI's, and the changelog is by version, its newest release the package's version."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")
ROOT = Path(__file__).resolve().parents[1]
#: where a doc tells history instead of the code as it is
HISTORY = re.compile(
    r"\bmachines? [A-F]\b|\bmachines [A-F]-[A-F]\b|\btried\b|\bnot kept\b|\bthe (code|commit) before\b"
    r"|\bno GPU (has been|was) lent\b",
    re.IGNORECASE,
)
CURRENT_DOCS = [ROOT / "README.md", ROOT / "camera_rigs" / "README.md", ROOT / "examples" / "README.md"]
CURRENT_DOCS += sorted((ROOT / "docs").glob("*.md"))  # docs/results/ holds the dated records


@pytest.mark.parametrize("doc", CURRENT_DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_docs_carry_no_machine_letters_or_history(doc):
    found = [f"{n}: {line.strip()}" for n, line in enumerate(doc.read_text().splitlines(), 1) if HISTORY.search(line)]
    assert not found, f"{doc.relative_to(ROOT)}: history belongs in docs/results/:\n" + "\n".join(found)


def test_the_history_pattern_finds_what_it_is_for():
    for line in ("machine B of the README", "machines A-F", "tried and not kept", "the code before rooms"):
        assert HISTORY.search(line), line
    for line in ("the machine's cores", "a 2-core machine", "the body before the background alone"):
        assert not HISTORY.search(line), line


@pytest.mark.parametrize("doc", CURRENT_DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_lead_to_files(doc):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", doc.read_text()):
        if not re.match(r"[a-z]+://", target):
            assert (doc.parent / target).exists(), f"{doc.relative_to(ROOT)} links to a missing {target}"


def test_readme_is_a_short_guide_whose_test_command_is_ci():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert f"```bash\n{ci}\n```" in readme, "README's test command and .ci/run differ"
    assert "bash scripts/setup.sh && simxr-data render --rig quest2" in readme
    assert readme.count("## Speed") == 1 and "(SimXR's residual force, as in PHC's residual force" in readme


def test_changelog_is_by_version_and_its_newest_release_is_the_package_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    versions = re.findall(r"^## \[([^\]]+)\](?: - (\d{4}-\d{2}-\d{2}))?$", text, re.MULTILINE)
    assert versions[0] == ("Unreleased", "") and all(date for _, date in versions[1:])
    released = [tuple(int(x) for x in v.split(".")) for v, _ in versions[1:]]
    assert released == sorted(released, reverse=True) and (0, 1, 0) in released
    assert [d for _, d in versions[1:]] == sorted((d for _, d in versions[1:]), reverse=True)
    assert versions[1][0] == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    sections = set(re.findall(r"^### (.+)$", text, re.MULTILINE))
    assert sections <= {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}, sections
