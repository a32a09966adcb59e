"""Opening a lutgen table read-only, into the data class the policy takes
(``lutgen.load_table``; the export reads a table the same way)."""

from __future__ import annotations

from lutgen import FIELDS, FIELDS_3D, LoadedTable, load_table

__all__ = ["FIELDS", "FIELDS_3D", "Table", "open_table"]

#: A table loaded into memory (:class:`lutgen.LoadedTable`).
Table = LoadedTable
#: Read a complete table of a known schema (:func:`lutgen.load_table`).
open_table = load_table
