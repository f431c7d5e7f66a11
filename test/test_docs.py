"""The documentation that cannot drift: docs/parameters.md is the schema's, the README stays a
front door, and every relative link of the README and docs/ reaches a file and a heading."""

from pathlib import Path
import re

from auv_domp.config.reference import markdown

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]
LINK = re.compile(r'\]\(([^)\s]+)\)')


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


def anchors(page: Path) -> set[str]:
    return {slug(line.lstrip('#')) for line in page.read_text().splitlines()
            if line.startswith('#')}


def test_the_parameter_reference_is_generated_from_the_schema():
    page = (REPO / 'docs' / 'parameters.md').read_text()
    assert page == markdown(), ('docs/parameters.md is stale: run auv-domp params --markdown '
                                '> docs/parameters.md')


def test_the_readme_is_a_front_door_with_every_page_one_link_away():
    text = (REPO / 'README.md').read_text()
    assert len(text.splitlines()) < 350
    linked = {target.split('#')[0] for target in LINK.findall(text)}
    pages = {f'docs/{page.name}' for page in PAGES[1:]}
    assert pages <= linked, pages - linked


def test_every_relative_link_reaches_a_file_and_a_heading():
    broken = []
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if '://' in target:
                continue
            path, _, anchor = target.partition('#')
            destination = (page.parent / path).resolve() if path else page
            if not destination.exists():
                broken.append(f'{page.name}: {target} (no file)')
            elif anchor and destination.suffix == '.md' and anchor not in anchors(destination):
                broken.append(f'{page.name}: {target} (no heading)')
    assert not broken, broken
