"""
Why a Gaussian low-pass and not a Butterworth: the ringing at contact onset and release.

Tool1's pushes and door strategies (seed 0, 240 Hz): the weakest element's raw stress
series is low-passed at the same -3 dB cutoff by the Gaussian of the conditioning and by
a 4th-order Butterworth run forward and backward (``scipy.signal.filtfilt``, zero phase)
at the physics rate, zero-padded, then read on the same 200 Hz grid. Printed: the peak
stress and the damage of each, and their ratios. Run: env/run.sh python
scripts/studies/fea/filter_choice.py  (about 5 s with a warm FEA cache)
"""

from lifespan_fea.conditioning import condition_series
from lifespan_fea.damage import element_damage
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_fea.service import default_cache_dir
import numpy as np
from rul_convergence import make_env, strategies
from scipy.signal import butter, filtfilt


def main() -> None:
    model = ToolModel.from_id('tool1', cache_dir=default_cache_dir())
    cfg = model.config.conditioning
    cutoff = model.cutoff_hz
    histories = {}
    for task, name, run in strategies('tool1'):
        env = make_env(task, 'tool1', 240.0)
        histories[name] = run(env, 0)
        env.close()
    # filtfilt squares the magnitude response: design for -3 dB of the pair at the cutoff.
    fs = 1.0 / float(np.median(np.diff(next(iter(histories.values())).time)))
    b, a = butter(4, cutoff / (0.5 * fs) / 1.0905)
    print('cutoff %.3g Hz; peak |stress| (MPa) and damage of the weakest element' % cutoff)
    print('%-32s %9s %9s %7s %11s %11s %9s' % ('strategy', 'Gauss', 'Butter', 'ratio',
                                               'D Gauss', 'D Butter', 'ratio'))
    for name, h in histories.items():
        e = estimate_rul(model, h).weakest_element
        raw = model.element_measure.measure_of(
            model.stress_history(h, np.array([e]), conditioned=False), np.array([e]))[:, 0]
        grid, gauss = condition_series(h.time, raw, cfg)
        # The Butterworth at the raw rate (zero-padded like the grid), then onto the grid.
        pad = int(3 * fs / cutoff)
        out = filtfilt(b, a, np.concatenate([np.zeros(pad), raw, np.zeros(pad)]))
        t = np.concatenate([h.time[0] - np.arange(pad, 0, -1) / fs, h.time,
                            h.time[-1] + np.arange(1, pad + 1) / fs])
        butter_out = np.interp(grid, t, out, left=0.0, right=0.0)
        dg = element_damage(gauss, model.tool.material)
        db = element_damage(butter_out, model.tool.material)
        pg, pb = np.abs(gauss).max() / 1e6, np.abs(butter_out).max() / 1e6
        print('%-32s %9.3f %9.3f %7.3f %11.3g %11.3g %9.2f' % (name, pg, pb, pb / pg, dg, db,
                                                               db / dg))


if __name__ == '__main__':
    main()
