"""``python -m fishocp.cli``: the command line."""
from fishocp.cli.app import main

main()
