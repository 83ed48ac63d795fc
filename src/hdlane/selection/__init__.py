"""The selection algorithms both diversity stages use.

- :mod:`.core_set` — diverse core sets (``select_diverse``, Algorithm 1 of the paper, and its ablations)
- :mod:`.ms_ssim` — all-pairs MS-SSIM between the images of one set
"""
