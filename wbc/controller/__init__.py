"""The unified controller (Eqs. 44–47) and its configuration, inputs and outputs."""

from wbc.controller.command import Command, ContactState
from wbc.controller.config import (
    ContactReleaseConfig,
    ContactSafetyConfig,
    ControllerConfig,
    CooperativeConfig,
)
from wbc.controller.config_io import load_config, save_config
from wbc.controller.contact import Contact
from wbc.controller.controller import UnifiedController

__all__ = [
    "Command",
    "Contact",
    "ContactReleaseConfig",
    "ContactSafetyConfig",
    "ContactState",
    "ControllerConfig",
    "CooperativeConfig",
    "UnifiedController",
    "load_config",
    "save_config",
]
