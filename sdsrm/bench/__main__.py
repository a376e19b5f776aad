"""``python -m sdsrm.bench`` is ``sdsrm-bench``."""

import sys

from .cli import main

sys.exit(main())
