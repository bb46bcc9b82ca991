"""Text hygiene (issue 14, item 7): no text of a sample speaks of the generator, for every template family.

Captions, summaries, descriptions, construction steps and prompts describe the part; they may name its kind in
plain words ("V pulley", "slotted plate") but never the generator: no "template", "level", "L3", "family",
"generator", "seed", sample id or template identifier. The short texts carry no program identifier at all; the
long description and the construction steps may quote the program's own feature and parameter names (so a text
lines up with its program), and nothing else written with underscores.
"""

from __future__ import annotations

import re

import pytest

from cadforge.templates import all_templates, generate, get_template
from cadforge.text.descriptions import deterministic_descriptions, record_facts, template_paraphrases
from cadforge.text.facts import GENERATOR_TEXT

SEEDS = (0, 1)
FAMILIES = [t.name for t in all_templates()]
SHORT = ("caption", "short_caption", "summary", "deterministic_caption")
LONG = ("description",)
IDENTIFIER = re.compile(r"\b[A-Za-z][A-Za-z0-9]*_[A-Za-z0-9_]+\b")
TEMPLATE_NAMES = re.compile(r"\b(?:" + "|".join(sorted((re.escape(n) for n in FAMILIES if "_" in n), key=len, reverse=True))
                            + r")\b")  # identifiers; a one-word family ("knob") is a plain word


def _texts(name: str, seed: int) -> tuple[dict[str, str], dict[str, str], set[str]]:
    """(short texts, long texts, the program's feature and parameter names) of one generated sample."""
    part = generate(name, seed)
    tree = part.to_tree()
    facts = record_facts(tree, part.build(), level=get_template(name).level, template=name)
    desc, row = deterministic_descriptions(facts, tree), template_paraphrases(facts, tree, seed)
    short = {k: desc[k] for k in SHORT} | {"paraphrase caption": row["caption"]}
    short |= {f"prompt {i}": p for i, p in enumerate(row["prompts"])}
    long = {k: desc[k] for k in LONG} | {"paraphrase description": row["description"]}
    long |= {f"step {i + 1}": s for i, s in enumerate(desc["construction_steps"])}
    names = {n["name"] for n in tree["features"]} | {n["id"] for n in tree["features"]}
    names |= {p["name"] for p in tree["parameters"]}
    return short, long, names


@pytest.mark.parametrize("name", FAMILIES)
def test_no_generator_words_in_any_text(name):
    for seed in SEEDS:
        short, long, names = _texts(name, seed)
        for field, text in (short | long).items():
            assert not GENERATOR_TEXT.search(text), (name, seed, field, GENERATOR_TEXT.search(text), text)
            assert not TEMPLATE_NAMES.search(text), (name, seed, field, TEMPLATE_NAMES.search(text), text)
        for field, text in short.items():
            assert not IDENTIFIER.search(text), (name, seed, field, IDENTIFIER.search(text), text)
        for field, text in long.items():
            foreign = set(IDENTIFIER.findall(text)) - names
            assert not foreign, (name, seed, field, foreign, text)


def test_the_banned_words_are_caught():
    """The patterns this test relies on do fire on the leaks issue 14 reported."""
    leaks = ["comes from the shaft_coupling template at level 3", "an L3 part", "a part of the flange family",
             "made by the generator with seed 7", "sample cf_0000012"]
    for leak in leaks:
        assert GENERATOR_TEXT.search(leak) or TEMPLATE_NAMES.search(leak), leak
    assert IDENTIFIER.search("a wrench_flat_1_tool cutout")
    assert not GENERATOR_TEXT.search("a 40 mm flanged bushing with a levelled face, seeded knurl")
