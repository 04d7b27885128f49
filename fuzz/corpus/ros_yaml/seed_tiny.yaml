# c
---
image: "m.pgm"
resolution: 0.5
origin: [ -1.5 , 2.0, 0.0 ]
negate: false
occupied_thresh: 0.65
free_thresh: '0.196'
mode: raw
