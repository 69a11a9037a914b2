#!/usr/bin/env python3
"""Gallery strip of one render directory: the frame (sensor.png, else image.png), the labels in
colour and the overlay, side by side, each halved in size (2 x 2 box filter), written as an
8-bit RGB PNG. Python's standard library only (zlib, struct): no image package is needed.

Usage: compose.py RENDER_DIR OUT.png
"""
import json
import os
import struct
import sys
import zlib


def read_png(path):
    """Grayscale or RGB, 8 or 16 bits, non-interlaced (what eyeray writes) -> (w, h, channels, rows of ints)."""
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        raise ValueError(path + ': not a PNG')
    pos, idat, header = 8, b'', None
    while pos < len(data):
        (n,) = struct.unpack('>I', data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b'IHDR':
            header = struct.unpack('>IIBBBBB', body)
        elif kind == b'IDAT':
            idat += body
    w, h, bits, colour, _, _, interlace = header
    if interlace or colour not in (0, 2) or bits not in (8, 16):
        raise ValueError(path + ': unsupported PNG layout')
    channels = 1 if colour == 0 else 3
    bpp = channels * bits // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(h):
        f, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(list(line) if bits == 8 else [line[2 * k] * 256 + line[2 * k + 1] for k in range(w * channels)])
        prev = line
    return w, h, channels, bits, rows


def write_rgb_png(path, w, h, rows):
    raw = b''.join(b'\x00' + bytes(r) for r in rows)

    def chunk(kind, body):
        return struct.pack('>I', len(body)) + kind + body + struct.pack('>I', zlib.crc32(kind + body) & 0xffffffff)

    png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0))
    png += chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b'')
    tmp = path + '.tmp'
    with open(tmp, 'wb') as f:
        f.write(png)
    os.replace(tmp, path)


# A colour per label (render.json's names): dark background, the eye's parts in warm/cool hues.
PALETTE = {'background': (0, 0, 0), 'sclera': (230, 230, 230), 'iris': (40, 120, 220), 'pupil': (20, 20, 80),
           'cornea_other': (120, 60, 160), 'led': (255, 255, 0), 'skin': (200, 150, 120),
           'eyelid_margin': (220, 80, 80), 'eyelash': (70, 40, 20), 'glint': (0, 255, 255),
           'tear_meniscus': (0, 200, 120)}


def to_rgb(w, h, channels, bits, rows, scale=None, labels=None):
    out = []
    for r in rows:
        line = []
        for x in range(w):
            if labels is not None:
                line.extend(labels.get(r[x], (255, 0, 255)))
            elif channels == 3:
                line.extend(r[3 * x:3 * x + 3])
            else:
                v = r[x] if scale is None else min(255, round(r[x] * scale))
                line.extend((v, v, v))
        out.append(line)
    return out


def halve(w, h, rows):
    hw, hh = w // 2, h // 2
    out = []
    for y in range(hh):
        a, b = rows[2 * y], rows[2 * y + 1]
        out.append([(a[6 * x + c] + a[6 * x + 3 + c] + b[6 * x + c] + b[6 * x + 3 + c] + 2) // 4
                    for x in range(hw) for c in range(3)])
    return hw, hh, out


def main():
    directory, out_path = sys.argv[1], sys.argv[2]
    render = json.load(open(os.path.join(directory, 'render.json')))
    names = {value: name for name, value in render['labels'].items()}
    frame = os.path.join(directory, 'sensor.png')
    scale = None
    if not os.path.exists(frame):
        frame = os.path.join(directory, 'image.png')
    w, h, ch, bits, rows = read_png(frame)
    if bits == 16:  # a sensor frame of more than 8 bits holds its digital numbers unscaled
        scale = 255.0 / ((1 << render['sensor']['adc_bits']) - 1)
    panels = [to_rgb(w, h, ch, bits, rows, scale)]
    lw, lh, lch, lbits, lrows = read_png(os.path.join(directory, 'labels.png'))
    panels.append(to_rgb(lw, lh, lch, lbits, lrows, labels={v: PALETTE.get(n, (255, 0, 255)) for v, n in names.items()}))
    ow, oh, och, obits, orows = read_png(os.path.join(directory, 'overlay.png'))
    panels.append(to_rgb(ow, oh, och, obits, orows))
    halved = [halve(w, h, p)[2] for p in panels]
    hw, hh = w // 2, h // 2
    gap = [255] * (3 * 4)
    rows_out = [sum((p[y] + (gap if k < 2 else []) for k, p in enumerate(halved)), []) for y in range(hh)]
    write_rgb_png(out_path, 3 * hw + 8, hh, rows_out)


if __name__ == '__main__':
    main()
