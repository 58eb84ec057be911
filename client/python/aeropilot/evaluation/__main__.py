"""``python -m aeropilot.evaluation``: the aeropilot-eval command line."""
import sys

from aeropilot.evaluation.cli import main

sys.exit(main())
