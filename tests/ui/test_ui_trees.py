"""The panels as drawn today match ``docs/ui/*.txt`` (regenerate with ``make ui-trees``): CI catches a
panel that changed without its documented tree (and the README walkthrough written from it)."""

from __future__ import annotations

import difflib

import pytest

from tests.ui import harness


@pytest.mark.skipif(not harness.SAMPLE.exists(), reason="sample_scenes/aizu_clean.blend is missing")
@pytest.mark.parametrize("state", list(harness.STATES))
def test_the_documented_tree_is_what_the_panels_draw(state, registered):
    path = harness.TREES / f"{state}.txt"
    assert path.exists(), f"{path} is missing: run make ui-trees"
    want = path.read_text(encoding="utf-8")
    got = harness.tree(state)
    diff = "".join(difflib.unified_diff(want.splitlines(True), got.splitlines(True), str(path), "drawn now", n=1))
    assert got == want, f"the panels changed; run make ui-trees and update the README's walkthrough:\n{diff}"
