import sys

from sb3_gaits.cli import main

sys.exit(main())
