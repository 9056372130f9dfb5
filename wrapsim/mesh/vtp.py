"""Reader for VTK XML PolyData (``.vtp``), the format OpenSim ships bone geometry in.

Supported: ``ascii``, inline ``binary`` (base64) and ``appended`` data (raw or
base64), uncompressed or compressed with ``vtkZLibDataCompressor`` or
``vtkLZMADataCompressor``, ``UInt32`` or ``UInt64`` headers, either byte
order, several pieces.  Polygons are fan-triangulated and triangle strips
split into triangles.  Anything else is a :class:`~wrapsim.MeshError` that
says what was found.
"""

from __future__ import annotations

import base64
import lzma
import os
import xml.etree.ElementTree as ET
import zlib

import numpy as np

from ..errors import MeshError

_TYPES = {
    "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2",
    "Int32": "i4", "UInt32": "u4", "Int64": "i8", "UInt64": "u8",
    "Float32": "f4", "Float64": "f8",
}
_DECOMPRESSORS = {
    "vtkZLibDataCompressor": zlib.decompress,
    "vtkLZMADataCompressor": lzma.decompress,
}


def read_vtp(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read the triangles of a ``.vtp`` file.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    V : (n, 3) float64
        Point coordinates, in the file's units.
    F : (m, 3) int64
        Triangles (polygons fan-triangulated, strips split).

    Raises
    ------
    MeshError
        When the file is not PolyData, uses an unsupported encoding or
        compressor, or its arrays are inconsistent.
    """
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        return _parse(raw)
    except MeshError as err:
        raise MeshError(f"{os.fspath(path)}: {err}") from None


def _parse(raw: bytes) -> tuple[np.ndarray, np.ndarray]:
    appended = b""
    cut = raw.find(b"<AppendedData")
    if cut >= 0:
        tag_end = raw.find(b">", cut)
        underscore = raw.find(b"_", tag_end)
        close = raw.rfind(b"</AppendedData>")
        if tag_end < 0 or underscore < 0 or close < underscore:
            raise MeshError("malformed <AppendedData> section")
        encoding = _attribute(raw[cut:tag_end], b"encoding") or "raw"
        appended = raw[underscore + 1:close]
        if encoding == "base64":
            appended_format = "base64"
        elif encoding == "raw":
            appended_format = "raw"
        else:
            raise MeshError(f"unsupported AppendedData encoding {encoding!r}; expected 'raw' or 'base64'")
        raw = raw[:cut] + b"</VTKFile>"
    else:
        appended_format = "raw"
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as err:
        raise MeshError(f"not a readable VTK XML file ({err})") from None
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise MeshError(f"expected a VTKFile of type 'PolyData'; got {root.tag!r} of type {root.get('type')!r}")
    ctx = _Context(
        header=np.dtype(_TYPES.get(root.get("header_type", "UInt32"), "u4")),
        byteorder="<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">",
        compressor=root.get("compressor"),
        appended=appended,
        appended_format=appended_format,
    )
    if ctx.compressor is not None and ctx.compressor not in _DECOMPRESSORS:
        raise MeshError(f"unsupported compressor {ctx.compressor!r}; expected one of {sorted(_DECOMPRESSORS)}")
    pieces = root.findall("./PolyData/Piece")
    if not pieces:
        raise MeshError("the file has no <PolyData><Piece>")
    vertices, faces, base = [], [], 0
    for piece in pieces:
        points = piece.find("./Points/DataArray")
        if points is None:
            raise MeshError("a Piece has no <Points> array")
        P = ctx.array(points)
        if P.size % 3:
            raise MeshError(f"Points must have 3 components; got {P.size} values")
        P = P.reshape(-1, 3)
        tris = _cells(ctx, piece, "Polys", _fan) + _cells(ctx, piece, "Strips", _strip)
        T = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
        vertices.append(P.astype(np.float64))
        faces.append(T + base)
        base += len(P)
    F = np.concatenate(faces)
    if len(F) == 0:
        raise MeshError("the file has no polygons or triangle strips")
    return np.concatenate(vertices), F


def _attribute(tag: bytes, name: bytes) -> str | None:
    key = b" " + name + b'="'
    i = tag.find(key)
    if i < 0:
        return None
    j = tag.find(b'"', i + len(key))
    return tag[i + len(key):j].decode("ascii", "replace")


class _Context:
    """Encoding settings of one file, and decoding of its DataArrays."""

    def __init__(self, header, byteorder, compressor, appended, appended_format):
        self.header = header.newbyteorder(byteorder)
        self.byteorder = byteorder
        self.compressor = compressor
        self.appended = appended
        self.appended_format = appended_format

    def array(self, element: ET.Element) -> np.ndarray:
        kind = element.get("type")
        if kind not in _TYPES:
            raise MeshError(f"DataArray {element.get('Name')!r} has unsupported type {kind!r}")
        dtype = np.dtype(_TYPES[kind]).newbyteorder(self.byteorder)
        fmt = element.get("format", "ascii")
        if fmt == "ascii":
            text = (element.text or "").split()
            try:
                return np.array(text, dtype=np.float64 if dtype.kind == "f" else np.int64)
            except ValueError as err:
                raise MeshError(f"DataArray {element.get('Name')!r}: bad ascii value ({err})") from None
        if fmt == "binary":
            return self._decode_base64(element.text or "", dtype, element)
        if fmt == "appended":
            offset = int(element.get("offset", "0"))
            if self.appended_format == "base64":
                text = self.appended.decode("ascii", "replace").strip()
                return self._decode_base64(_base64_tail(text, offset), dtype, element)
            return self._decode_raw(self.appended[offset:], dtype, element)
        raise MeshError(f"DataArray {element.get('Name')!r} has unsupported format {fmt!r}")

    def _decode_raw(self, data: bytes, dtype, element) -> np.ndarray:
        h = self.header.itemsize
        if self.compressor is None:
            (nbytes,) = np.frombuffer(data[:h], self.header)
            body = data[h:h + int(nbytes)]
            return self._values(body, int(nbytes), dtype, element)
        nblocks = int(np.frombuffer(data[:h], self.header)[0])
        head = np.frombuffer(data[:h * (3 + nblocks)], self.header).astype(np.int64)
        sizes = head[3:]
        start = h * (3 + nblocks)
        blocks = []
        for size in sizes:
            blocks.append(data[start:start + size])
            start += size
        return self._inflate(head, blocks, dtype, element)

    def _decode_base64(self, text: str, dtype, element) -> np.ndarray:
        text = "".join(text.split())
        h = self.header.itemsize
        try:
            if self.compressor is None:
                # The header may be encoded on its own or together with the data.
                head_chars = _b64_chars(h)
                head = base64.b64decode(text[:head_chars])
                (nbytes,) = np.frombuffer(head[:h], self.header)
                together = base64.b64decode(text)
                if len(together) >= h + nbytes:
                    body = together[h:h + int(nbytes)]
                else:
                    body = base64.b64decode(text[head_chars:])
                return self._values(body, int(nbytes), dtype, element)
            first = base64.b64decode(text[:_b64_chars(h)])
            nblocks = int(np.frombuffer(first[:h], self.header)[0])
            head_chars = _b64_chars(h * (3 + nblocks))
            head = np.frombuffer(base64.b64decode(text[:head_chars])[:h * (3 + nblocks)], self.header)
            head = head.astype(np.int64)
            payload = base64.b64decode(text[head_chars:])
        except (ValueError, base64.binascii.Error) as err:
            raise MeshError(f"DataArray {element.get('Name')!r}: bad base64 data ({err})") from None
        blocks, start = [], 0
        for size in head[3:]:
            blocks.append(payload[start:start + size])
            start += size
        return self._inflate(head, blocks, dtype, element)

    def _inflate(self, head, blocks, dtype, element) -> np.ndarray:
        nblocks, block_size, last_size = (int(x) for x in head[:3])
        decompress = _DECOMPRESSORS[self.compressor]
        try:
            body = b"".join(decompress(b) for b in blocks)
        except (zlib.error, lzma.LZMAError) as err:
            raise MeshError(f"DataArray {element.get('Name')!r}: cannot decompress ({err})") from None
        expected = block_size * (nblocks - 1) + (last_size or block_size) if nblocks else 0
        return self._values(body, expected, dtype, element)

    @staticmethod
    def _values(body: bytes, nbytes: int, dtype, element) -> np.ndarray:
        if len(body) < nbytes or nbytes % dtype.itemsize:
            raise MeshError(
                f"DataArray {element.get('Name')!r}: expected {nbytes} bytes of {element.get('type')}; "
                f"got {len(body)}"
            )
        values = np.frombuffer(body[:nbytes], dtype)
        return values.astype(np.float64 if dtype.kind == "f" else np.int64)


def _b64_chars(nbytes: int) -> int:
    return 4 * ((nbytes + 2) // 3)


def _base64_tail(text: str, offset: int) -> str:
    return text[offset:]


def _cells(ctx: _Context, piece: ET.Element, kind: str, split) -> list[np.ndarray]:
    section = piece.find(kind)
    if section is None:
        return []
    arrays = {a.get("Name"): a for a in section.findall("DataArray")}
    if "connectivity" not in arrays or "offsets" not in arrays:
        raise MeshError(f"<{kind}> needs 'connectivity' and 'offsets' arrays; got {sorted(arrays)}")
    conn = ctx.array(arrays["connectivity"]).astype(np.int64)
    offsets = ctx.array(arrays["offsets"]).astype(np.int64)
    if len(offsets) == 0:
        return []
    if np.any(np.diff(offsets) < 0) or offsets[0] < 0 or offsets[-1] != len(conn):
        raise MeshError(
            f"<{kind}> offsets must rise to the connectivity length {len(conn)}; got last offset {offsets[-1]}"
        )
    starts = np.concatenate([[0], offsets[:-1]])
    out = []
    for size in np.unique(offsets - starts):
        sel = (offsets - starts) == size
        if size < 3:
            raise MeshError(f"<{kind}> has {int(sel.sum())} cells with fewer than 3 points")
        idx = starts[sel][:, None] + np.arange(size)
        out.append(split(conn[idx]))
    return out


def _fan(cells: np.ndarray) -> np.ndarray:
    """(k, s) polygons -> (k*(s-2), 3) triangles (0, i, i+1)."""
    s = cells.shape[1]
    tris = [cells[:, [0, i, i + 1]] for i in range(1, s - 1)]
    return np.stack(tris, axis=1).reshape(-1, 3)


def _strip(cells: np.ndarray) -> np.ndarray:
    """(k, s) triangle strips -> triangles with alternating orientation."""
    s = cells.shape[1]
    tris = []
    for i in range(s - 2):
        tri = cells[:, [i, i + 1, i + 2]] if i % 2 == 0 else cells[:, [i + 1, i, i + 2]]
        tris.append(tri)
    return np.stack(tris, axis=1).reshape(-1, 3)
