"""``python -m pathrl.compare ...``: :func:`pathrl.compare.run.main`."""

from pathrl.compare.run import main

main()
