"""Bundled data: the object catalogue, the demo scene and the robot profiles.

A wheel installs this folder as the package ``dbrp_scenes`` (see ``pyproject.toml``); code finds
the files through ``planning.resources.bundled_file``, never by a path relative to a module.
"""
