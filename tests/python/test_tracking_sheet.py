"""Marker sheets: true scale in the PNG (at its DPI) and in the PDF (in points), ids, board."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")
pypdf = pytest.importorskip("pypdf")

from snake.cli import main  # noqa: E402
from snake.hw.tracking.calibration import charuco_board  # noqa: E402
from snake.hw.tracking.layout import MarkerLayout, default_floor_markers  # noqa: E402
from snake.hw.tracking.sheet import marker_sheets, rasterize  # noqa: E402

DPI = 150.0


def detect(img: np.ndarray, dictionary: int = cv2.aruco.DICT_4X4_50):
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary),
                                  cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(img)
    if ids is None:
        return {}
    return {int(i): np.asarray(c, float).reshape(4, 2) for i, c in zip(ids.ravel(), corners,
                                                                      strict=True)}


def side_px(c: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


@pytest.fixture(scope="module")
def sheets(tmp_path_factory):
    out = tmp_path_factory.mktemp("sheet")
    assert main(["markers", "--out", str(out / "sheet.png"), "--dpi", str(DPI)]) == 0
    assert main(["markers", "--out", str(out / "sheet.pdf")]) == 0
    return out


def test_png_pages_show_every_marker_at_true_size(sheets) -> None:
    """Each printed black square measures its layout size: at 150 dpi 1 px = 0.17 mm, and
    OpenCV's polygon corners on a clean binary image are within ~1 px, hence 0.3 mm."""
    layout = MarkerLayout(floor_markers=default_floor_markers())
    sizes = {i: layout.body_marker_size for i in layout.body_ids}
    sizes[layout.goal_id] = layout.goal_marker_size
    sizes.update({m.marker_id: m.size for m in layout.floor_markers})
    found = {}
    pages = sorted(sheets.glob("sheet-*.png"))
    assert len(pages) >= 3
    for p in pages:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        # the PNG records its DPI (pHYs, pixels per metre)
        raw = p.read_bytes()
        k = raw.index(b"pHYs")
        ppm = int.from_bytes(raw[k + 4:k + 8], "big")
        assert abs(ppm * 0.0254 - DPI) < 0.5
        found.update({i: side_px(c) * 25.4 / DPI for i, c in detect(img).items()})
    assert set(sizes) <= set(found), f"missing {sorted(set(sizes) - set(found))}"
    for i, size in sizes.items():
        assert abs(found[i] - size * 1e3) < 0.3, (i, found[i])


def test_forward_arrow_points_along_marker_x(sheets) -> None:
    """The arrow under a body marker is parallel to ArUco corner 0 -> 1 (the marker x axis,
    i.e. the body's forward direction when glued as printed): right on the page."""
    img = cv2.imread(str(sorted(sheets.glob("sheet-*.png"))[0]), cv2.IMREAD_GRAYSCALE)
    c = detect(img)[1]
    x_axis = c[1] - c[0]
    assert x_axis[0] > 0 and abs(x_axis[1]) < 0.01 * x_axis[0]


def test_pdf_has_true_scale_pages_and_markers(sheets) -> None:
    """Independent read of the PDF (pypdf): A4 MediaBox in points, and the black rectangles of
    page 1 painted at 8 px/mm form markers 1..5 whose side is 50 mm (+-0.2 mm)."""
    reader = pypdf.PdfReader(str(sheets / "sheet.pdf"))
    assert len(reader.pages) >= 3
    box = reader.pages[0].mediabox
    assert abs(float(box.width) - 595.276) < 0.01 and abs(float(box.height) - 841.89) < 0.01
    scale = 8.0 * 25.4 / 72.0  # px per pt (8 px/mm)
    h_pt = float(box.height)
    img = np.full((round(h_pt * scale), round(float(box.width) * scale)), 255, np.uint8)
    grey = 0.0
    for operands, op in reader.pages[0].get_contents().operations:
        if op == b"g":
            grey = float(operands[0])
        elif op == b"re":
            x, y, w, h = (float(v) for v in operands)
            x0, x1 = round(x * scale), round((x + w) * scale)
            y0, y1 = round((h_pt - y - h) * scale), round((h_pt - y) * scale)
            img[y0:y1, x0:x1] = round(255 * grey)
    found = detect(img)
    assert set(found) >= {1, 2, 3, 4, 5}
    for i in range(1, 6):
        # OpenCV puts corners on boundary pixel centres (1 px = 0.125 mm short)
        assert abs(side_px(found[i]) / 8.0 - 50.0) < 0.2
    text = reader.pages[0].extract_text()
    assert "B1 head" in text and "forward" in text


def test_charuco_page_is_the_board_the_detector_expects() -> None:
    """Rasterised board page: OpenCV's CharucoDetector with the same board finds all 24 inner
    corners, spaced one 35 mm square apart."""
    board = charuco_board()
    pages = marker_sheets(MarkerLayout(), board)
    img = rasterize(pages[-1], DPI)
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(img)
    assert ids is not None and len(ids) == 24
    c = corners.reshape(-1, 2)[np.argsort(ids.ravel())]
    step = np.linalg.norm(c[1] - c[0])  # neighbouring corners along a row
    assert abs(step * 25.4 / DPI - 35.0) < 0.3


def test_markers_command_rejects_bad_output(tmp_path) -> None:
    assert main(["markers", "--out", str(tmp_path / "sheet.svg")]) == 1
    assert main(["markers", "--out", str(tmp_path / "s.pdf"), "--marker", "40"]) == 1
    assert not list(tmp_path.iterdir())


def test_pdf_is_well_formed(sheets) -> None:
    """xref offsets point at their objects (what strict readers check)."""
    raw = (sheets / "sheet.pdf").read_bytes()
    start = int(raw[raw.rindex(b"startxref") + 9:].split()[0])
    rows = raw[start:].split(b"\n")[3:]
    for n, row in enumerate(rows[: int(raw[start:].split(b"\n")[1].split()[1]) - 1], 1):
        off = int(row.split()[0])
        assert raw[off:].startswith(b"%d 0 obj" % n)
    stream = raw.index(b"stream\n") + 7
    assert zlib.decompressobj().decompress(raw[stream:stream + 64])  # content is deflated
