"""``python -m mgtool.cli`` (as ``python -m mgtool``)."""
from .app import main

raise SystemExit(main())
