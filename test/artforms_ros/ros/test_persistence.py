"""ros.persistence: a periodic save is counted, and a failing one is reported and survived."""

from artforms_ros.ros.persistence import autosave


def test_a_save_is_counted_and_a_failing_one_is_reported_not_raised():
    counts: dict[str, int] = {}
    errors: list[str] = []
    assert autosave(lambda: None, "the memory", counts, errors.append) and counts == {"autosaves": 1}

    def full():
        raise OSError("No space left on device")

    assert autosave(full, "the memory", counts, errors.append) is False
    assert counts == {"autosaves": 1} and errors == ["autosave of the memory failed: No space left on device"]
