"""python -m artforms_ros.cli"""

import sys

from artforms_ros.cli.main import main

sys.exit(main())
