"""``python -m lvsim.cli``: the same app as the ``lvsim`` console script."""

from lvsim.cli import main

main()
