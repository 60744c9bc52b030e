"""`python -m rig_host.schedule_planner`."""

import sys

from rig_host.schedule_planner.cli import main

sys.exit(main())
