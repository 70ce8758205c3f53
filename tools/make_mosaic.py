#!/usr/bin/python3
"""Writes a mosaic of some images of a Cinema database: the README's picture
of what tools/demo.sh renders.

    /usr/bin/python3 tools/make_mosaic.py DB OUT.png [--columns 4] [--rows 2] [--tile 200]

Takes the images of data.csv's rows evenly spaced over the database, scaled to
`tile` pixels, on a white background. Debian's python3-matplotlib brings the
imaging library (PIL) used here.
"""
import argparse
import csv
import os

from PIL import Image


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("db")
    parser.add_argument("out")
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--rows", type=int, default=2)
    parser.add_argument("--tile", type=int, default=200)
    args = parser.parse_args()
    with open(os.path.join(args.db, "data.csv"), newline="") as f:
        table = list(csv.reader(f))
    header, rows = table[0], table[1:]
    file_column = next(i for i, c in enumerate(header) if c.startswith("FILE"))
    count = min(len(rows), args.columns * args.rows)
    picked = [rows[(k * len(rows)) // count] for k in range(count)]
    mosaic = Image.new("RGB", (args.columns * args.tile, args.rows * args.tile), "white")
    for k, row in enumerate(picked):
        image = Image.open(os.path.join(args.db, row[file_column])).convert("RGBA")
        image.thumbnail((args.tile, args.tile), Image.LANCZOS)
        tile = Image.new("RGBA", (args.tile, args.tile), (255, 255, 255, 255))
        tile.alpha_composite(image, ((args.tile - image.width) // 2,
                                     (args.tile - image.height) // 2))
        mosaic.paste(tile.convert("RGB"), ((k % args.columns) * args.tile,
                                           (k // args.columns) * args.tile))
    # An adaptive palette keeps the committed picture small.
    mosaic.quantize(colors=128, method=Image.MEDIANCUT).save(args.out, optimize=True)


if __name__ == "__main__":
    main()
