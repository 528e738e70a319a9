"""``python -m compare.cli``: the ``cubestudy`` command."""

import sys

from . import main

sys.exit(main())
