import sys

from seqmotion.cli import main

sys.exit(main())
