"""``python -m fishocp`` is the ``fishocp`` command."""
from fishocp.cli.app import main

main()
