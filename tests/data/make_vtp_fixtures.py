"""Write the VTP fixtures of tests/mesh/test_vtp.py with VTK's own writer.

The fixtures are the tibia of tests/data/meshes written by
``vtkXMLPolyDataWriter`` in every encoding wrapsim reads, so the reader is
checked against an independent implementation of the format.  VTK is not a
test dependency; this script is run by hand (``pip install vtk``) and its
output committed:

    python tests/data/make_vtp_fixtures.py
"""

import pathlib

import vtk

HERE = pathlib.Path(__file__).parent
SOURCE = HERE / "meshes" / "tibia_r.vtp"

reader = vtk.vtkXMLPolyDataReader()
reader.SetFileName(str(SOURCE))
reader.Update()
polydata = reader.GetOutput()

VARIANTS = {
    "binary_u32": dict(mode="binary", header=32, compressor=None),
    "binary_u64": dict(mode="binary", header=64, compressor=None),
    "binary_zlib": dict(mode="binary", header=32, compressor="zlib"),
    "binary_zlib_u64": dict(mode="binary", header=64, compressor="zlib"),
    "binary_lzma": dict(mode="binary", header=32, compressor="lzma"),
    "appended_raw": dict(mode="appended", header=32, compressor=None, raw=True),
    "appended_raw_zlib": dict(mode="appended", header=64, compressor="zlib", raw=True),
    "appended_base64": dict(mode="appended", header=32, compressor=None, raw=False),
    "appended_base64_zlib": dict(mode="appended", header=32, compressor="zlib", raw=False),
}

for name, opts in VARIANTS.items():
    w = vtk.vtkXMLPolyDataWriter()
    w.SetFileName(str(HERE / f"tibia_{name}.vtp"))
    w.SetInputData(polydata)
    w.SetHeaderTypeToUInt64() if opts["header"] == 64 else w.SetHeaderTypeToUInt32()
    if opts["compressor"] is None:
        w.SetCompressorTypeToNone()
    elif opts["compressor"] == "zlib":
        w.SetCompressorTypeToZLib()
        w.SetBlockSize(1024)  # several blocks per array
    else:
        w.SetCompressorTypeToLZMA()
    if opts["mode"] == "binary":
        w.SetDataModeToBinary()
    else:
        w.SetDataModeToAppended()
        w.SetEncodeAppendedData(0 if opts["raw"] else 1)
    w.Write()
    print("wrote", name)
