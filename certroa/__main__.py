import sys

from certroa.cli import main

sys.exit(main())
