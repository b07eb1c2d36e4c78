"""``python -m tether_gym.training``: the same as ``python train.py`` and ``tether-gym train``."""

import sys

from tether_gym.training import main

sys.exit(main())
