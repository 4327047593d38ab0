"""drivers.errors: the drivers' error root is an OSError (an IOError) and its timeout is also
a TimeoutError, as docs/architecture.md says, so callers can catch either builtin."""

from __future__ import annotations

import pytest

from inbetween.drivers.errors import DriverError, DriverTimeout


def test_driver_error_roots_subclass_the_builtins():
    assert issubclass(DriverError, OSError) and DriverError is not OSError
    assert issubclass(DriverTimeout, DriverError) and issubclass(DriverTimeout, TimeoutError)
    assert not issubclass(DriverError, TimeoutError)  # only the timeout is a timeout


def test_a_timeout_is_caught_by_each_of_its_roots():
    for root in (TimeoutError, OSError, DriverError):
        with pytest.raises(root, match="^servo ID 3: no status within 0.050 s$"):
            raise DriverTimeout("servo ID 3: no status within 0.050 s")
