"""Test-session set-up: the same numba build as the ``wavecouple`` command.

The CLI chooses, before numba compiles anything, whether kernels use gather instructions
(:mod:`coupler.gathers`); the tests run on the build a user's run gets on this machine.
``WAVECOUPLE_GATHERS=on`` (or ``off``) pins it.
"""


def pytest_configure(config):
    from coupler.gathers import choose

    choose()
