"""The Blender fixtures (``fresh_blend``, ``synth_dancer_scene``, ``make_rig``) for the UI tests, and the add-on
registered for one test (``registered``)."""

from __future__ import annotations

import pytest

from tests.blender.conftest import fresh_blend, make_rig, synth_dancer_scene  # noqa: F401 (fixtures)


@pytest.fixture
def registered():
    import dance_keypose

    dance_keypose.register()
    yield
    dance_keypose.unregister()
