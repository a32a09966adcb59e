"""The shipped table configs, installed as the package data ``lutgen.configs``
(see ``lutgen config --help``). Tables built here (``*.zarr``) are not part of
the package."""
