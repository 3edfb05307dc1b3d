"""`python -m wakesteer.cli ...`: the command line, as the console script `wakesteer` runs it."""
import sys

from wakesteer.cli import main

sys.exit(main())
