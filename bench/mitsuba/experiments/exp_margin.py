# Experiment: Mitsuba grid mapping [i_min-0.5, i_max+0.5] (margin 0.5) vs the naive [i_min, i_max]
# (margin 0.0) on the coarse blocks grid, against murk. Run from bench/mitsuba after
# `check.py blocks` (it reads out/blocks.murk1.exr and out/blocks.murk2.exr).
import os, sys, numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
import mitsuba as mi; mi.set_variant('scalar_rgb')
import murk2mitsuba as m
k1 = np.array(mi.Bitmap('out/blocks.murk1.exr'))[..., :3]; k2 = np.array(mi.Bitmap('out/blocks.murk2.exr'))[..., :3]
k = (k1 + k2) / 2
for margin in (0.5, 0.0):
    m.GRID_MARGIN = margin
    a = m.render('scenes/blocks.json', spp=64, seed=1); b = m.render('scenes/blocks.json', spp=64, seed=2)
    im = (a + b) / 2
    print(margin, 'mean', im.reshape(-1,3).mean(0), 'murk', k.reshape(-1,3).mean(0), 'rmse', np.sqrt(((im-k)**2).mean()))
