import sys

from lsys_studio.cli import main

sys.exit(main())
