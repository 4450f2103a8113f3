import sys

from parl.bench import main

sys.exit(main())
