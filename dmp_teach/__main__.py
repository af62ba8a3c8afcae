import sys

from dmp_teach.cli import main

sys.exit(main())
