"""A scenario's controllers start from the base configuration (``wbc reproduce --config``)."""

from wbc.controller.config import ContactSafetyConfig, ControllerConfig
from wbc.scenarios import collision
from wbc.scenarios.provenance import base_config, overridden


def test_the_collision_controller_keeps_the_files_contact_safety_but_its_clip(planar4):
    base = ControllerConfig(
        v_max=0.2, contact_safety=ContactSafetyConfig(task_scale_rise_time=1.0, clip_onset=True)
    )
    with base_config(base):
        plain = collision.collision_controller(planar4, "kkt", True)
        clipped = collision.collision_controller(planar4, "kkt", True, clip_onset=True)
        replaced = overridden()
    for ctrl, clip in ((plain, False), (clipped, True)):
        safety = ctrl.config.contact_safety
        assert safety.task_scale_rise_time == 1.0 and safety.clip_onset is clip
        assert ctrl.config.v_max == 0.2
    # Only the clip of the file's contact safety was replaced, and the report says so.
    assert "contact_safety.clip_onset" in replaced
    assert not any(name.startswith("contact_safety.task") for name in replaced)
    assert "contact_safety" not in replaced


def test_without_a_base_the_collision_controller_is_the_defaults_but_the_clip(planar4):
    ctrl = collision.collision_controller(planar4, "kkt", True, clip_onset=True)
    assert ctrl.config.contact_safety == ContactSafetyConfig(clip_onset=True)
