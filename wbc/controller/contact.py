"""The contact report the controller takes; defined in :mod:`wbc.contact`, below sensing and
control both, and re-exported here for ``from wbc.controller.contact import Contact``."""

from wbc.contact import Contact

__all__ = ["Contact"]
