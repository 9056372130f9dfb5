"""VTP reading: every shipped bone, every encoding VTK writes, and hand-made files."""

import base64
import struct
import zlib

import numpy as np
import pytest
from conftest import BONES, DATA_DIR, bone_path

import wrapsim
from wrapsim.mesh.vtp import read_vtp

ENCODINGS = sorted(p.stem.removeprefix("tibia_") for p in DATA_DIR.glob("tibia_*.vtp"))


@pytest.mark.parametrize("name", BONES)
def test_every_bone_reads(name):
    V, F = read_vtp(bone_path(name))
    text = bone_path(name).read_text()
    n_points = int(text.split('NumberOfPoints="')[1].split('"')[0])
    n_polys = int(text.split('NumberOfPolys="')[1].split('"')[0])
    assert V.shape == (n_points, 3) and F.shape == (n_polys, 3)
    assert V.dtype == np.float64 and F.dtype == np.int64
    # Bones are in metres: a human bone is between 5 cm and 60 cm long.
    assert 0.05 < np.ptp(V, axis=0).max() < 0.6


def test_vtk_fixtures_cover_every_encoding():
    assert {"binary_u32", "binary_u64", "binary_zlib", "binary_lzma", "appended_raw",
            "appended_raw_zlib", "appended_base64", "appended_base64_zlib"} <= set(ENCODINGS)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_vtk_written_encodings_match_ascii(encoding):
    """Files written by VTK's own writer (tests/data/make_vtp_fixtures.py) read like the ASCII original."""
    V0, F0 = read_vtp(bone_path("tibia_r"))
    V, F = read_vtp(DATA_DIR / f"tibia_{encoding}.vtp")
    np.testing.assert_array_equal(F, F0)
    # The fixtures store Float32: agreement to float32 rounding of coordinates below 0.5 m.
    np.testing.assert_allclose(V, V0, rtol=0, atol=3e-8)


def _vtp(points_xml: str, polys_xml: str, header: str = "", appended: bytes = b"") -> bytes:
    head = (
        f'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" {header}>'
        f'<PolyData><Piece NumberOfPoints="4" NumberOfPolys="2">'
        f"<Points>{points_xml}</Points><Polys>{polys_xml}</Polys></Piece></PolyData>"
    ).encode()
    tail = b'<AppendedData encoding="raw">_' + appended + b"</AppendedData>" if appended else b""
    return head + tail + b"</VTKFile>"


QUAD_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)


def _b64_block(values: np.ndarray, compress: bool) -> str:
    raw = values.tobytes()
    if not compress:
        return base64.b64encode(struct.pack("<I", len(raw)) + raw).decode()
    body = zlib.compress(raw)
    header = struct.pack("<4I", 1, len(raw), len(raw), len(body))
    return base64.b64encode(header).decode() + base64.b64encode(body).decode()


@pytest.mark.parametrize("compress", [False, True])
def test_handmade_binary(tmp_path, compress):
    pts = _b64_block(QUAD_V.astype("<f8"), compress)
    conn = _b64_block(np.array([0, 1, 2, 3], "<i8"), compress)
    offs = _b64_block(np.array([4], "<i8"), compress)
    header = 'compressor="vtkZLibDataCompressor"' if compress else ""
    xml = _vtp(
        f'<DataArray type="Float64" NumberOfComponents="3" format="binary">{pts}</DataArray>',
        f'<DataArray type="Int64" Name="connectivity" format="binary">{conn}</DataArray>'
        f'<DataArray type="Int64" Name="offsets" format="binary">{offs}</DataArray>',
        header,
    )
    path = tmp_path / "quad.vtp"
    path.write_bytes(xml)
    V, F = read_vtp(path)
    np.testing.assert_array_equal(V, QUAD_V)
    # One quad, fan-triangulated.
    np.testing.assert_array_equal(F, [[0, 1, 2], [0, 2, 3]])


def test_handmade_appended_raw(tmp_path):
    blocks, offsets = b"", []
    for arr in (QUAD_V.astype("<f4"), np.array([0, 1, 2, 3], "<i4"), np.array([4], "<i4")):
        offsets.append(len(blocks))
        blocks += struct.pack("<I", arr.nbytes) + arr.tobytes()
    xml = _vtp(
        f'<DataArray type="Float32" NumberOfComponents="3" format="appended" offset="{offsets[0]}"/>',
        f'<DataArray type="Int32" Name="connectivity" format="appended" offset="{offsets[1]}"/>'
        f'<DataArray type="Int32" Name="offsets" format="appended" offset="{offsets[2]}"/>',
        appended=blocks,
    )
    path = tmp_path / "quad.vtp"
    path.write_bytes(xml)
    V, F = read_vtp(path)
    np.testing.assert_array_equal(V, QUAD_V)
    np.testing.assert_array_equal(F, [[0, 1, 2], [0, 2, 3]])


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda s: s.replace('type="PolyData"', 'type="UnstructuredGrid"'), "PolyData"),
        (lambda s: s.replace('format="ascii"', 'format="hex"', 1), "unsupported format"),
        (lambda s: s.replace('type="Float32"', 'type="Float128"', 1), "unsupported type"),
        (lambda s: s.replace('compressor="vtkZLibDataCompressor"', 'compressor="vtkBrotliCompressor"'),
         "unsupported compressor"),
        (lambda s: s[: len(s) // 2], "not a readable VTK XML"),
        (lambda s: s.replace("<Polys>", "<Nothing>").replace("</Polys>", "</Nothing>"), "no polygons"),
        (lambda s: s.replace('Name="offsets"', 'Name="offs"'), "needs 'connectivity' and 'offsets'"),
    ],
)
def test_malformed_files_raise_mesh_error(tmp_path, mutate, message):
    text = bone_path("tibia_r").read_text()
    path = tmp_path / "bad.vtp"
    path.write_text(mutate(text))
    with pytest.raises(wrapsim.MeshError, match=message):
        read_vtp(path)


def test_bad_offsets_raise(tmp_path):
    text = bone_path("tibia_r").read_text()
    start = text.index('Name="offsets"')
    body_start = text.index(">", start) + 1
    first = text[body_start:].split()[0]
    bad = text[:body_start] + text[body_start:].replace(first, "999999", 1)
    path = tmp_path / "bad.vtp"
    path.write_text(bad)
    with pytest.raises(wrapsim.MeshError, match="offsets must rise"):
        read_vtp(path)


def test_truncated_compressed_data_raises(tmp_path):
    data = (DATA_DIR / "tibia_appended_raw_zlib.vtp").read_bytes()
    cut = data.index(b"_", data.index(b"<AppendedData")) + 200
    path = tmp_path / "cut.vtp"
    path.write_bytes(data[:cut] + b"</AppendedData></VTKFile>")
    with pytest.raises(wrapsim.MeshError):
        read_vtp(path)
