"""Robot side of the snake stack: wire protocol, host link, firmware simulator.

``snake.hw`` is pure Python: :mod:`snake.hw.protocol` mirrors
``firmware/common/protocol.h``; :mod:`snake.hw.link` runs the 30 Hz host loop over
python-can or UDP, authenticated by :mod:`snake.hw.secoc` (mirror of
``firmware/common/secoc.h``) and watched by :mod:`snake.hw.supervisor`;
:mod:`snake.hw.fwsim` starts the host build of the firmware; :mod:`snake.hw.recording`
writes and reads run recordings.
"""
