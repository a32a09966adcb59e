"""The policy: a table read back, interpolated, and solved live where the
table cannot be trusted. Numerics only, no I/O beyond opening the store;
no web framework. A layer, not an API: :mod:`lutserve`
re-exports what a user calls."""
