# ParaView's side of the end-to-end comparison (bench/throughput.sh): the
# Wavelet source on [-63,64]^3, RTData contoured at 157, coloured by height
# (ParaView's Elevation over the contour's z range, "Viridis (matplotlib)"),
# rendered from the same cinema views as `cinesched render --camera cinema`
# (render/camera.cpp: a Fibonacci spiral of directions, the camera at 3
# bounding-sphere radii, the sphere filling 1/1.08 of the frame) and every
# image written as RGBA PNG with a transparent background, as ours, by
# SaveScreenshot. Debian: apt-get install paraview
# python3-paraview.
#
#   mpiexec -n 2 pvbatch bench/pvbatch_cinema.py \
#       --images 40 --resolution 1024x1024 --out DIR [--export MESH.ply]
#
# Debian's ParaView renders through X (GLX, Mesa's llvmpipe here), also with
# --force-offscreen-rendering: start an X server first, e.g. `Xvfb :77 &` and
# DISPLAY=:77.
#
# --export writes the contour (one rank's pvbatch: the whole of it) as binary
# PLY for cinesched's mesh workload and renders nothing. Otherwise it prints
# one JSON line (rank 0): seconds per image of Render() alone over all views
# (render and IceT compositing), of SaveScreenshot() over all views (which
# renders again, reads the pixels back and writes the PNG), and the first
# view's time apart (the pipeline's update and the first render).
import argparse
import json
import math
import os
import time

from paraview.simple import (ColorBy, Contour, Elevation, GetActiveViewOrCreate,
                             GetColorTransferFunction, Render, SaveData, SaveScreenshot, Show,
                             Wavelet)
from paraview import servermanager

parser = argparse.ArgumentParser()
parser.add_argument("--images", type=int, default=40)
parser.add_argument("--resolution", default="1024x1024")
parser.add_argument("--out", default="out/pvbatch")
parser.add_argument("--export", default="")
args = parser.parse_args()
width, height = (int(v) for v in args.resolution.split("x"))

wavelet = Wavelet(WholeExtent=[-63, 64, -63, 64, -63, 64])
contour = Contour(Input=wavelet, ContourBy=["POINTS", "RTData"], Isosurfaces=[157.0])
if args.export:
    SaveData(args.export, proxy=contour, FileType="Binary")
    print(json.dumps({"exported": args.export}))
    raise SystemExit(0)

contour.UpdatePipeline()
lo = contour.GetDataInformation().GetBounds()
elevation = Elevation(Input=contour, LowPoint=[0, 0, lo[4]], HighPoint=[0, 0, lo[5]])
view = GetActiveViewOrCreate("RenderView")
view.ViewSize = [width, height]
view.OrientationAxesVisibility = 0
view.UseColorPaletteForBackground = 0
view.Background = [0, 0, 0]
display = Show(elevation, view)
ColorBy(display, ("POINTS", "Elevation"))
GetColorTransferFunction("Elevation").ApplyPreset("Viridis (matplotlib)", True)

# The cinema views of render/camera.cpp, for the contour's bounds.
centre = [0.5 * (lo[2 * k] + lo[2 * k + 1]) for k in range(3)]
radius = math.sqrt(sum((0.5 * (lo[2 * k + 1] - lo[2 * k])) ** 2 for k in range(3)))
fov = 2 * math.degrees(math.atan(math.tan(math.asin(1 / 3.0)) * 1.08))
if width < height:  # the short side is horizontal: widen vertically
    fov = 2 * math.degrees(math.atan(math.tan(math.radians(fov / 2)) * height / width))
golden = math.pi * (3 - math.sqrt(5))
views = []
for i in range(args.images):
    z = 1 - (2 * i + 1) / args.images
    rxy = math.sqrt(max(0.0, 1 - z * z))
    azimuth = math.fmod(golden * i, 2 * math.pi)
    polar = math.acos(z)
    out = [rxy * math.cos(azimuth), rxy * math.sin(azimuth), z]
    up = [-math.cos(polar) * math.cos(azimuth), -math.cos(polar) * math.sin(azimuth),
          math.sin(polar)]
    views.append(([centre[k] + out[k] * 3 * radius for k in range(3)], up))


def look(i):
    position, up = views[i]
    view.CameraPosition = position
    view.CameraFocalPoint = centre
    view.CameraViewUp = up
    view.CameraViewAngle = fov


rank = servermanager.vtkProcessModule.GetProcessModule().GetPartitionId()
ranks = servermanager.vtkProcessModule.GetProcessModule().GetNumberOfLocalPartitions()
if rank == 0:
    os.makedirs(args.out, exist_ok=True)
t0 = time.perf_counter()
look(0)
Render(view)
first = time.perf_counter() - t0
t0 = time.perf_counter()
for i in range(args.images):
    look(i)
    Render(view)
render = (time.perf_counter() - t0) / args.images
t0 = time.perf_counter()
for i in range(args.images):
    look(i)
    SaveScreenshot(os.path.join(args.out, "image_%04d.png" % i), view,
                   ImageResolution=[width, height], TransparentBackground=1)
screenshot = (time.perf_counter() - t0) / args.images
if rank == 0:
    files = [os.path.join(args.out, "image_%04d.png" % i) for i in range(args.images)]
    print(json.dumps({
        "ranks": ranks,
        "images": args.images,
        "resolution": args.resolution,
        "triangles": contour.GetDataInformation().GetNumberOfCells(),
        "first_view_seconds": first,
        "render_seconds_per_image": render,
        "screenshot_seconds_per_image": screenshot,
        "png_bytes_per_image": sum(os.path.getsize(f) for f in files) / len(files),
    }))
