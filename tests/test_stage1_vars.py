"""The deck's stage-1 variable list (``stage1_vars``) matches its stage-1 restart key.

Both are read from the deck itself, so the test stays true when a stage-1
variable is added to both, and fails when it is added to one only: every
index variable that the key names is in the list, and every listed
variable (but ``size``, which acts through W, H and g) feeds the key,
directly or through the deck's derived variables (``Wb`` from ``W``,
``nrows`` from ``H``, ...).
"""

import re

import pytest

from ljbreak import scenario
from ljbreak.deckvars import deck_files, deck_variables, string_variable

pytestmark = pytest.mark.python_only

DECK = scenario.DECK
_DEFINITION = re.compile(r"variable\s+(\w+)\s+(?:index|equal|string|atom)\s+([^\n]*)")
_REFERENCE = re.compile(r"v_(\w+)|\$\{(\w+)\}")


def references(text):
    return {a or b for a, b in _REFERENCE.findall(text)}


def definitions(text):
    """Variable name to the names its definitions refer to (all definitions of it)."""
    found = {}
    for name, body in _DEFINITION.findall(text):
        found.setdefault(name, set()).update(references(body))
    return found


def feeds(names, defs):
    """The names and every variable they are derived from, transitively."""
    seen, todo = set(), list(names)
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo += defs.get(n, ())
    return seen


def test_stage1_list_matches_the_restart_key():
    text = "\n".join(path.read_text() for path in deck_files(DECK))   # the includes too
    listed = string_variable(DECK, scenario.STAGE1_VARIABLE).split()
    key_line = re.search(r"^variable\s+key\s+string\s+(.*)$", text, re.M)
    assert listed and key_line, "the deck defines stage1_vars and the stage-1 key"
    in_key = references(key_line.group(1))
    overridable = set(deck_variables(DECK))
    missing = sorted(in_key & overridable - set(listed))
    assert not missing, f"the stage-1 key uses {missing}, which stage1_vars does not list"
    reach = feeds(in_key, definitions(text))
    extra = sorted(set(listed) - reach - {"size"})
    assert not extra, f"stage1_vars lists {extra}, which the stage-1 key does not depend on"
    assert scenario.stage1_variables(DECK) == tuple(listed)


def test_a_deck_without_the_list_has_none(tmp_path):
    deck = tmp_path / "in.deck"
    deck.write_text("variable D index 1\n# Stage 1 depends on: a, m (prose is not read)\n")
    assert scenario.stage1_variables(deck) == ()
