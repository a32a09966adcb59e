"""The C99 export: ``table.bin`` and the C library (``c/steptiming.h``,
``c/steptiming.c``) that answers over it, or solves live without a table.

A layer, not an API: :mod:`lutgen` re-exports what a user calls."""
