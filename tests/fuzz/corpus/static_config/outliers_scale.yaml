format: rigcal-camera-only-1
outliers: {reject: true, threshold_sigmas: 4.0, max_rounds: 10, scale: image}
