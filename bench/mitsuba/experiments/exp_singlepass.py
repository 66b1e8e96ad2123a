# Experiment: single-pass chromatic volpath in Mitsuba on the furnace scene (answer 1).
# Run from bench/mitsuba.
import os, sys, numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
import mitsuba as mi; mi.set_variant('scalar_rgb')
import drjit as dr; dr.set_thread_count(2)
import murk2mitsuba as m
d, _ = m.to_mitsuba('scenes/furnace.json', spp=64, channel=0)
grid = d['medium0_box']['interior']['sigma_t']
data = np.array(grid['data'])[..., 0]
st = np.array([4., 8., 16.])  # sigma_s of furnace.json; scale 8 was channel 0 -> data holds density*2
grid['data'] = mi.TensorXf(np.ascontiguousarray(data[..., None] * st, dtype=np.float32))
d['medium0_box']['interior']['scale'] = 1.0
d['medium0_box']['interior']['albedo'] = {'type': 'rgb', 'value': [1, 1, 1]}
for s in (1, 2):
    im = np.array(mi.render(mi.load_dict(d), seed=s))[..., :3]
    print('single-pass seed', s, im.reshape(-1, 3).mean(0))
