"""``python -m pathrl.plan``: :func:`pathrl.plan.cli.main`."""

from pathrl.plan.cli import main

main()
