"""Printable marker sheets at true scale: body, goal and floor markers and a ChArUco board.

A sheet is a list of :class:`Page` objects holding primitives in millimetres (origin at the
top-left corner of the paper, ``y`` down).  Two back-ends draw the same primitives: a minimal
PDF writer (vector rectangles, so the printer reproduces the exact size; print at 100 % /
"actual size") and a rasteriser to PNG at a stated DPI.  Marker bits come from
``cv2.aruco.generateImageMarker`` at one pixel per cell, the board layout from
:class:`cv2.aruco.CharucoBoard`, so what is printed is what the detector expects.
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from snake.hw.tracking.layout import MarkerLayout, default_floor_markers

log = logging.getLogger(__name__)

#: Paper sizes (width, height) in portrait, mm.
PAPER_MM = {"a4": (210.0, 297.0), "letter": (215.9, 279.4), "a3": (297.0, 420.0)}
#: Page margin kept free of markers (printers do not print to the edge), mm.
MARGIN_MM = 8.0
MM_PER_PT = 25.4 / 72.0


@dataclass
class Rect:
    """Filled axis-aligned rectangle: top-left ``(x, y)``, size ``(w, h)`` mm, grey 0..1."""

    x: float
    y: float
    w: float
    h: float
    grey: float = 0.0


@dataclass
class Polygon:
    """Filled polygon, points (N, 2) mm, grey 0..1."""

    points: np.ndarray
    grey: float = 0.0


@dataclass
class Outline:
    """Closed polyline (cut line), points (N, 2) mm, stroke width mm, grey 0..1."""

    points: np.ndarray
    width: float = 0.2
    grey: float = 0.6


@dataclass
class Text:
    """Text with its baseline starting at ``(x, y)`` mm; ``size`` is the cap height, mm."""

    x: float
    y: float
    text: str
    size: float = 3.0


@dataclass
class Page:
    """One sheet of paper: size mm and its primitives."""

    width: float
    height: float
    items: list = field(default_factory=list)
    title: str = ""


def marker_bits(dictionary: str, marker_id: int) -> np.ndarray:
    """Cells of a marker including its black border, True = black, shape (n + 2, n + 2)."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = d.markerSize + 2
    img = cv2.aruco.generateImageMarker(d, int(marker_id), cells, borderBits=1)
    return img < 128


def marker_items(bits: np.ndarray, x: float, y: float, side: float) -> list:
    """Rectangles of the black cells of a marker whose black square has ``side`` mm at
    top-left ``(x, y)``; adjacent black cells in a row are merged into one rectangle."""
    n = bits.shape[0]
    cell = side / n
    out = []
    for r in range(n):
        c = 0
        while c < n:
            if bits[r, c]:
                c0 = c
                while c < n and bits[r, c]:
                    c += 1
                out.append(Rect(x + c0 * cell, y + r * cell, (c - c0) * cell, cell))
            else:
                c += 1
    return out


def arrow_items(x0: float, y: float, length: float, width: float) -> list:
    """A right-pointing arrow (the marker's printed ``x`` axis = forward) from ``x0``."""
    head = min(3.0 * width, 0.4 * length)
    shaft = Rect(x0, y - width / 2, length - head, width)
    tip = Polygon(np.array([[x0 + length - head, y - 1.5 * width], [x0 + length, y],
                            [x0 + length - head, y + 1.5 * width]]))
    return [shaft, tip]


def marker_card(dictionary: str, marker_id: int, side_mm: float, x: float, y: float,
                label: str, forward: bool) -> tuple[list, float, float]:
    """A marker with a white quiet zone of one cell, a dashed cut line 2 mm further out, its
    label and (for markers with a direction) the forward arrow under it.

    Returns the items and the card's width and height, mm.
    """
    bits = marker_bits(dictionary, marker_id)
    cut = 2.0
    quiet = side_mm / bits.shape[0] + cut
    text_h = 2.5
    w = side_mm + 2 * quiet
    h = w + (4.6 if forward else 2.2) * text_h
    items: list = [Outline(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]))]
    items += marker_items(bits, x + quiet, y + quiet, side_mm)
    ty = y + w + 0.2 * text_h
    items.append(Text(x + cut, ty, f"{label}  id {marker_id}  {side_mm:g} mm", text_h))
    if forward:
        ty += 2.4 * text_h
        items.append(Text(x + cut, ty, "forward", text_h))
        x0 = x + cut + 16.0
        items += arrow_items(x0, ty - 0.5 * text_h, w - 2 * cut - 16.0, 0.25 * text_h)
    return items, w, h


def _flow(cards: list, paper: tuple[float, float], title: str) -> list[Page]:
    """Place cards left to right, top to bottom, starting new pages when full; the page
    orientation (portrait or landscape) is the one that needs fewer pages."""
    portrait = _flow_on(cards, (min(paper), max(paper)), title)
    landscape = _flow_on(cards, (max(paper), min(paper)), title)
    return landscape if len(landscape) < len(portrait) else portrait


def _flow_on(cards: list, page_size: tuple[float, float], title: str) -> list[Page]:
    pw, ph = page_size
    gap = 5.0
    pages: list[Page] = []
    page: Page | None = None
    x = y = row_h = 0.0
    for place, w, h in cards:
        if page is not None and x + w > pw - MARGIN_MM:
            x, y, row_h = MARGIN_MM, y + row_h + gap, 0.0
        if w > pw - 2 * MARGIN_MM:
            raise ValueError(f"a {w:.0f} mm marker card does not fit the paper")
        if page is None or y + h > ph - MARGIN_MM:
            page = Page(pw, ph, [Text(MARGIN_MM, MARGIN_MM + 4, title, 3.5)], title)
            pages.append(page)
            x, y, row_h = MARGIN_MM, MARGIN_MM + 10, 0.0
        page.items += place(x, y)
        x += w + gap
        row_h = max(row_h, h)
    return pages


def charuco_page(board: cv2.aruco.CharucoBoard, dictionary: str,
                 paper: tuple[float, float]) -> Page:
    """The board centred on a landscape page, with its parameters printed under it."""
    pw, ph = max(paper), min(paper)
    sq = board.getSquareLength() * 1e3
    mk = board.getMarkerLength() * 1e3
    nx, ny = board.getChessboardSize()
    bw, bh = nx * sq, ny * sq
    x0, y0 = (pw - bw) / 2, MARGIN_MM + 8
    if bw > pw - 2 * MARGIN_MM or y0 + bh + 10 > ph - MARGIN_MM:
        raise ValueError(f"ChArUco board {bw:.0f} x {bh:.0f} mm does not fit the paper")
    page = Page(pw, ph, [], "ChArUco board")
    # chessboard: markers sit in the white squares; the other squares are black
    marker_squares = {}
    for mid, pts in zip(np.asarray(board.getIds()).ravel(), board.getObjPoints(), strict=True):
        p = np.asarray(pts).reshape(-1, 3)[:, :2] * 1e3
        centre = p.mean(axis=0)
        marker_squares[(int(centre[0] // sq), int(centre[1] // sq))] = (int(mid), p.min(axis=0))
    for j in range(ny):
        for i in range(nx):
            if (i, j) not in marker_squares:
                page.items.append(Rect(x0 + i * sq, y0 + j * sq, sq, sq))
    for mid, top_left in marker_squares.values():
        page.items += marker_items(marker_bits(dictionary, mid), x0 + top_left[0],
                                   y0 + top_left[1], mk)
    page.items.append(Outline(np.array([[x0, y0], [x0 + bw, y0], [x0 + bw, y0 + bh],
                                        [x0, y0 + bh]]), 0.2, 0.6))
    page.items.append(Text(x0, y0 + bh + 5, f"ChArUco {nx} x {ny} squares, square {sq:g} mm, "
                           f"marker {mk:g} mm, {dictionary}", 2.5))
    page.items.append(Text(x0, y0 + bh + 10, f"snake camera calibrate --charuco {nx}x{ny} "
                           f"--square {sq:g} --marker {mk:g} --dictionary {dictionary} "
                           "IMAGES... -o camera.json", 2.5))
    page.items.append(Text(x0, MARGIN_MM + 4, "Print at 100 % (actual size); measure a square: "
                           f"{sq:g} mm. Glue flat on a rigid board.", 3.5))
    return page


def marker_sheets(layout: MarkerLayout, board: cv2.aruco.CharucoBoard | None,
                  board_dictionary: str = "DICT_5X5_50", paper: str = "a4") -> list[Page]:
    """All pages: body and goal markers, floor markers, then the ChArUco board.

    Parameters
    ----------
    layout : MarkerLayout
        Ids and sizes; floor markers default to :func:`default_floor_markers` if it has none.
    board : cv2.aruco.CharucoBoard or None
        Calibration board to append, or None.
    board_dictionary : str
        Dictionary name of ``board`` (OpenCV does not expose it by name).
    paper : str
        A key of :data:`PAPER_MM`.
    """
    size = PAPER_MM[paper]
    d = layout.dictionary

    def card(mid, side, label, forward):
        _, w, h = marker_card(d, mid, side, 0, 0, label, forward)
        return (lambda x, y: marker_card(d, mid, side, x, y, label, forward)[0], w, h)

    names = ["B1 head", "B2", "B3", "B4", "B5 tail"]
    robot = [card(i, layout.body_marker_size * 1e3, n, True)
             for i, n in zip(layout.body_ids, names, strict=True)]
    pages = _flow(robot, size, "Body markers: glue centred, arrow towards the head. "
                               "Print at 100 %.")
    floor = layout.floor_markers or default_floor_markers()
    fl = [card(layout.goal_id, layout.goal_marker_size * 1e3, "goal", False)]
    fl += [card(m.marker_id, m.size * 1e3,
                f"floor x {m.x:+.3f} y {m.y:+.3f} yaw {np.rad2deg(m.yaw):g} deg", True)
           for m in floor]
    pages += _flow(fl, size, "Goal and floor markers (arrow = surveyed yaw). Print at 100 %.")
    if board is not None:
        pages.append(charuco_page(board, board_dictionary, size))
    return pages


# ------------------------------------------------------------------------------ PDF
def _pdf_escape(s: str) -> str:
    s = s.encode("latin-1", "replace").decode("latin-1")
    return s.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")


def _pdf_content(page: Page) -> bytes:
    k = 1.0 / MM_PER_PT  # mm -> pt
    H = page.height

    def pt(x, y):
        return f"{x * k:.3f} {(H - y) * k:.3f}"

    ops = []
    for it in page.items:
        if isinstance(it, Rect):
            ops.append(f"{it.grey:.3f} g {it.x * k:.3f} {(H - it.y - it.h) * k:.3f} "
                       f"{it.w * k:.3f} {it.h * k:.3f} re f")
        elif isinstance(it, Polygon):
            p = it.points
            path = " ".join([f"{pt(*p[0])} m", *(f"{pt(*q)} l" for q in p[1:])])
            ops.append(f"{it.grey:.3f} g {path} h f")
        elif isinstance(it, Outline):
            p = it.points
            path = " ".join([f"{pt(*p[0])} m", *(f"{pt(*q)} l" for q in p[1:])])
            ops.append(f"{it.grey:.3f} G {it.width * k:.3f} w [{2 * k:.2f} {1.5 * k:.2f}] 0 d "
                       f"{path} h S [] 0 d")
        elif isinstance(it, Text):
            # Helvetica cap height is 0.718 em
            ops.append(f"0 g BT /F1 {it.size / 0.718 * k:.2f} Tf {pt(it.x, it.y)} Td "
                       f"({_pdf_escape(it.text)}) Tj ET")
    return "\n".join(ops).encode("latin-1")


def write_pdf(pages: list[Page], path: str | Path) -> None:
    """Write ``pages`` as a PDF with one MediaBox per page at true size (1 mm = 72/25.4 pt)."""
    objs: list[bytes] = []

    def add(body: bytes) -> int:
        objs.append(body)
        return len(objs)

    catalog = add(b"")
    pages_obj = add(b"")
    font = add(b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica "
               b"/Encoding /WinAnsiEncoding >>")
    kids = []
    for p in pages:
        data = zlib.compress(_pdf_content(p))
        stream = add(b"<< /Length %d /Filter /FlateDecode >>\nstream\n" % len(data) + data
                     + b"\nendstream")
        box = f"[0 0 {p.width / MM_PER_PT:.3f} {p.height / MM_PER_PT:.3f}]".encode()
        kids.append(add(b"<< /Type /Page /Parent %d 0 R /MediaBox " % pages_obj + box
                        + b" /Resources << /Font << /F1 %d 0 R >> >> /Contents %d 0 R >>"
                        % (font, stream)))
    objs[catalog - 1] = b"<< /Type /Catalog /Pages %d 0 R >>" % pages_obj
    objs[pages_obj - 1] = (b"<< /Type /Pages /Kids [" + b" ".join(b"%d 0 R" % k for k in kids)
                           + b"] /Count %d >>" % len(kids))
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for n, body in enumerate(objs, 1):
        offsets.append(len(out))
        out += b"%d 0 obj\n" % n + body + b"\nendobj\n"
    xref = len(out)
    out += b"xref\n0 %d\n0000000000 65535 f \n" % (len(objs) + 1)
    out += b"".join(b"%010d 00000 n \n" % o for o in offsets)
    out += b"trailer\n<< /Size %d /Root %d 0 R >>\nstartxref\n%d\n%%%%EOF\n" % (
        len(objs) + 1, catalog, xref)
    Path(path).write_bytes(bytes(out))


# ------------------------------------------------------------------------------ PNG
def rasterize(page: Page, dpi: float) -> np.ndarray:
    """Grey uint8 image of ``page`` at ``dpi`` (a pixel whose centre is inside a rectangle is
    filled, so a side of ``s`` mm is ``s / 25.4 * dpi`` px to within one pixel)."""
    k = dpi / 25.4
    img = np.full((round(page.height * k), round(page.width * k)), 255, np.uint8)
    for it in page.items:
        if isinstance(it, Rect):
            x0, x1 = round(it.x * k), round((it.x + it.w) * k)
            y0, y1 = round(it.y * k), round((it.y + it.h) * k)
            img[y0:y1, x0:x1] = round(255 * it.grey)
        elif isinstance(it, Polygon):
            cv2.fillPoly(img, [np.round(it.points * k * 16).astype(np.int32)],
                         round(255 * it.grey), cv2.LINE_AA, shift=4)
        elif isinstance(it, Outline):
            cv2.polylines(img, [np.round(it.points * k * 16).astype(np.int32)], True,
                          round(255 * it.grey), max(1, round(it.width * k)), cv2.LINE_AA,
                          shift=4)
        elif isinstance(it, Text):
            # Hershey simplex: cap height ~ 22 px at scale 1
            scale = it.size * k / 22.0
            cv2.putText(img, it.text, (round(it.x * k), round(it.y * k)),
                        cv2.FONT_HERSHEY_SIMPLEX, scale, 0, max(1, round(scale * 1.5)),
                        cv2.LINE_AA)
    return img


def write_sheets(pages: list[Page], path: str | Path, dpi: float = 300.0) -> list[Path]:
    """Write ``pages`` to ``path``: one PDF, or for ``.png`` one file per page
    (``name-1.png``, ``name-2.png``, ...) at ``dpi``, with the DPI stored in the PNG."""
    path = Path(path)
    if path.suffix.lower() == ".pdf":
        write_pdf(pages, path)
        return [path]
    if path.suffix.lower() != ".png":
        raise ValueError(f"--out must end in .pdf or .png, got {path.name!r}")
    out = []
    for n, page in enumerate(pages, 1):
        p = path.with_name(f"{path.stem}-{n}.png")
        _write_png_with_dpi(p, rasterize(page, dpi), dpi)
        out.append(p)
    return out


def _write_png_with_dpi(path: Path, img: np.ndarray, dpi: float) -> None:
    """PNG with a pHYs chunk, so image viewers and printers know the true size."""
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise ValueError(f"could not encode {path}")
    data = buf.tobytes()
    ppm = round(dpi / 0.0254)
    body = b"pHYs" + ppm.to_bytes(4, "big") * 2 + b"\x01"
    chunk = (len(body) - 4).to_bytes(4, "big") + body + zlib.crc32(body).to_bytes(4, "big")
    # insert after IHDR (8-byte signature + 25-byte IHDR chunk)
    path.write_bytes(data[:33] + chunk + data[33:])
