"""Sub-commands beyond ``simulate`` register themselves here."""
