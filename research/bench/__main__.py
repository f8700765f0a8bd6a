import sys

from research.bench.benchmark import main

sys.exit(main())
