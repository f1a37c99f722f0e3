"""Sub-commands beyond ``simulate`` register themselves here."""
from . import cli_modal  # noqa: F401
from . import cli_tspdr  # noqa: F401
from . import cli_sweep  # noqa: F401
from . import cli_periodic  # noqa: F401
from . import cli_continue  # noqa: F401
from . import cli_report  # noqa: F401
