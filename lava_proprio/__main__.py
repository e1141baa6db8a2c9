import sys

from lava_proprio.cli import main

sys.exit(main())
