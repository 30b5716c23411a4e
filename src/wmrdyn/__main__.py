from .io.cli import main
import sys

sys.exit(main())
