format: rigcal-hand-eye-1
outliers: {reject: true, scale: all}
