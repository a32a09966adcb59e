"""lutserve: the online policy layer over a lutgen table (and its HTTP shell)."""

__all__: list[str] = []
