"""Robot side of the snake stack: wire protocol, host link, firmware simulator.

``snake.hw`` is pure Python: :mod:`snake.hw.protocol` mirrors
``firmware/common/protocol.h``; :mod:`snake.hw.link` runs the 30 Hz host loop over
python-can or UDP; :mod:`snake.hw.fwsim` starts the host build of the firmware.
"""
