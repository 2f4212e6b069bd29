"""Byte-level pieces the OBJ and OFF fixes share (``io.obj``, ``io.off``)."""

from __future__ import annotations

import re

BOM = b"\xef\xbb\xbf"
"""UTF-8's byte-order mark, which editors on Windows write (trimesh reads it as text)."""

COMMENT = re.compile(rb"#[^\r\n]*")
"""A comment: ``#`` to the end of its line (either format's)."""
