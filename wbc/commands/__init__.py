"""Sub-commands of the ``wbc`` CLI; each module defines ``register(subparsers)``."""
