"""`python -m marvtools ...` is what `tools/marv ...` runs."""
import sys

from marvtools.cli import main

sys.exit(main())
