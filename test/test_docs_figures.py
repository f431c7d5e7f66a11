"""The figures the pages quote are what their commands print (``make docs`` regenerates them):
a figure that drifted fails here, naming its block."""

import pytest

from auv_domp import docs_figures

# The 3-D survey's runs are computed once per process and shared with test_vertical.py.
pytestmark = pytest.mark.xdist_group('test_vertical.py')


@pytest.mark.parametrize('name', list(docs_figures.BLOCKS))
def test_the_generated_figures_are_in_the_pages(name):
    differ = docs_figures.update(docs_figures.render([name]), write=False)
    assert not differ, f'{differ}: what the command prints has changed; run make docs'


def test_check_names_the_block_that_differs_and_make_docs_writes_it(
        tmp_path, monkeypatch, capsys):
    page = tmp_path / 'page.md'
    page.write_text('Held to <!-- make docs: figure -->0.030<!-- end: figure --> m.\n'
                    '<!-- make docs: table -->\n| a |\n<!-- end: table -->\n')
    monkeypatch.setattr(docs_figures, 'ROOT', tmp_path)
    monkeypatch.setattr(docs_figures, 'BLOCKS', {'figure': ('page.md', lambda: '0.004'),
                                                 'table': ('page.md', lambda: '| a |')})
    assert docs_figures.main(['--check']) == 1
    assert capsys.readouterr().out == 'differs: figure\n'
    assert 'Held to <!-- make docs: figure -->0.030' in page.read_text()  # --check wrote nothing
    assert docs_figures.main([]) == 0
    assert page.read_text().startswith('Held to <!-- make docs: figure -->0.004<!-- end')
    assert docs_figures.main(['--check']) == 0
    with pytest.raises(SystemExit):
        docs_figures.main(['nothing'])
