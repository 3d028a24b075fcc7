"""Reference recognizers of gdgr_bench (installed as ``gdgr_bench.baselines``).

Modules import each other by absolute name only, so they load both as
``baselines.<mod>`` (a source checkout) and ``gdgr_bench.baselines.<mod>``.
"""
