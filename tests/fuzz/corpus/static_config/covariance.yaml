format: rigcal-camera-only-1
fixed_intrinsics: auto
covariance: {time_correlation: true, correlation_block: 1.0}
outliers: {reject: true, threshold_sigmas: 4.0, max_rounds: 10}
