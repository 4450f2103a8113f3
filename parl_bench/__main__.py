import sys

from parl_bench import main

sys.exit(main())
