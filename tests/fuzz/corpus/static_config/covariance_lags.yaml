format: rigcal-camera-only-1
covariance: {time_correlation: true, correlation_block: 1.0, correlation_lags: 4}
