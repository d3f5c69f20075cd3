"""Sub-commands of the ``snake`` CLI that drive the learning stack (``train``, ``eval``)."""
