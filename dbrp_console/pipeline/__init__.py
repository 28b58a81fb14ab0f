"""The full pipeline measured on the stand-in (``dbrp bench pipeline``, issue 12).

One task: draw a random start and goal (:mod:`planning.kitchen`), lay both out on the
stand-in and photograph them (:mod:`.stage`), perceive the two images, plan from the
perceived scene, run the plan on the stand-in robot (which grips by position), read
the table back and compare it with the true goal (:mod:`.runner`). Failures get a first
cause by stage (:mod:`.classify`, :mod:`.monitor`); ``--verify-steps`` looks after every
step and compares the perceived table with the believed one (:mod:`.verify`, which the
console's executor calls too). See docs/architecture.md, "Pipeline benchmark".
"""
