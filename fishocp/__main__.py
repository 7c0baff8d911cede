"""``python -m fishocp`` is the ``fishocp`` command."""
from fishocp.cli import main

main()
