"""The `artforms` command (`main.main`; `python -m artforms_ros.cli`)."""
