"""Every example in grammars/ is indexed in grammars/README.md, and every .lsys example develops."""


import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.engines import derive

GRAMMARS = REPO / "grammars"
EXAMPLES = sorted(p for p in GRAMMARS.iterdir() if p.suffix in (".lsys", ".cell"))


def test_every_example_is_listed_in_the_index():
    index = (GRAMMARS / "README.md").read_text()
    missing = [p.name for p in EXAMPLES if f"`{p.name}`" not in index]
    assert not missing, f"add these to grammars/README.md: {missing}"


@pytest.mark.parametrize("path", [p for p in EXAMPLES if p.suffix == ".lsys"], ids=lambda p: p.name)
def test_every_lsys_example_parses_and_develops(path):
    model = lsys_studio.load(path)
    steps = int(model.settings_dict.get("steps", 3))
    word = derive(model, min(steps, 8))
    assert len(word) > 0
