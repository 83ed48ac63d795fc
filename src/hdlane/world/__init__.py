"""The world stage: one domain's map tiles, vehicle poses and camera.

- :mod:`.build` — the stage itself (``hdlane world``)
- :mod:`.poses` — vehicle poses: the table, and sampling them along lanes
- :mod:`.camera` — the pinhole camera with OpenCV's lens distortion, polyline clipping
- :mod:`.geometry` — rotations and frames shared by the three
- :mod:`.horizon` — the horizon cut: the share of the image above the road a detector never sees
- :mod:`.preselection` — thinning a large pose set to the least similar frames first
"""
