format: rigcal-truth-1
truth:
  - {name: camera.fx, value: 600, unit: px}
  - {name: clock.offset, value: -2.5, unit: s}
