# Not upstream: written for this collection: upstream launches map_server with the deprecated
# positional form `map_server willow-full-0.05.pgm 0.05`, which implies these defaults.
image: m.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
