"""The tuning page's requirements example is the bundled file (it had drifted from it).

``docs/user_guide/tuning.md`` shows "The bundled
``gnc_slosh/data/vehicles/expendable_requirements.toml``" as a TOML block; read as a
requirements file next to the bundled one, it must give the same requirements.
"""

import dataclasses
import re
from pathlib import Path

from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.requirements import load_requirements

PAGE = Path(__file__).resolve().parent.parent / "docs" / "user_guide" / "tuning.md"


def test_tuning_page_requirements_example_is_the_bundled_file(tmp_path):
    text = PAGE.read_text()
    head = text.index("The bundled\n`gnc_slosh/data/vehicles/expendable_requirements.toml`")
    block = re.search(r"```toml\n(.*?)```", text[head:], re.S)
    assert block is not None
    (tmp_path / "r.toml").write_text(block.group(1))
    shown = load_requirements(tmp_path / "r.toml")
    bundled = load_requirements(bundled_path("expendable_requirements", "requirements"))
    for field in ("margins", "gain_bands", "crossover", "structure", "hardware", "design"):
        assert getattr(shown, field) == getattr(bundled, field), field
    assert shown.name == bundled.name
    assert dataclasses.replace(shown, source=bundled.source,
                               provenance=bundled.provenance) == bundled
