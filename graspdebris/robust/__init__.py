"""Robustness: sampled errors, parallel runs (process pool or Ray), sweeps, metric studies.

perturb: ErrorModel, sample_errors, apply_errors; runner: run_jobs (serial, pool, Ray);
stats: wilson_interval, roc_auc, spearman, factor_table; sweep: run_sweep; study: run_study.
Imports no MuJoCo at module level (the workers import it when they validate).
"""
