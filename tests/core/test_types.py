"""RasterFrame index/coordinate conversions, checked by hand."""

import numpy as np

from gripdb.core.types import RasterFrame


def test_to_index_and_back():
    frame = RasterFrame(origin_mm=(-10.0, 5.0), pitch_mm=2.0, shape=(4, 6))
    # x = -10 + 2 j, y = 5 + 2 i: (−6, 9) is pixel (i = 2, j = 2)
    assert frame.to_index(np.array([-6.0, 9.0])).tolist() == [2, 2]          # a single point
    assert frame.to_index(np.array([[-6.0, 9.0], [100.0, -100.0]])).tolist() == [[2, 2], [0, 5]]  # clipped
    assert frame.to_xy(np.array([[2, 2], [3, 5]])).tolist() == [[-6.0, 9.0], [0.0, 11.0]]
