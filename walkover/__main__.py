"""`python -m walkover`: the command line."""
import sys

from walkover.cli.main import main

sys.exit(main())
