"""``python -m vt_policy_bridge.cli VERB ...`` (the same as ``vt-policy VERB ...``)."""

import sys

from vt_policy_bridge.cli import main

sys.exit(main())
