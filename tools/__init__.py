"""Repository tools: the scripts that write the evidence in ``docs/`` (fault table, stand-in
check, serial transcript, camera snapshot). Not part of the product and not in the wheel: they
may import every product package, and no product package imports them (docs/architecture.md
"Layout"). Run them from the checkout, e.g. ``python -m tools.fault_report``.
"""
