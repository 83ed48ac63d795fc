"""The surroundings stage: painted candidates of the diverse scenes and their diverse images.

- :mod:`.diversity` — the scenes to paint, pairwise MS-SSIM of each scene's candidates, the
  diverse images per scene, the synthetic training rows and the surroundings report
- :mod:`.label_consistency` — how readable the painted lanes are to a source-trained detector
"""
