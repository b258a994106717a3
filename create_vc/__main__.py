"""`python -m create_vc` runs the command line."""

from create_vc.cli import main

main()
