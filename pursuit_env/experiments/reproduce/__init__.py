"""`pursuit-env reproduce`: the paper's Sec. 6, its five experiments, Figs. 2 and 8-18, a GIF and a results table.

One module per job: `experiments` (the Sec. 6 table of games and the files they write), `games` (playing
them), `images` (what the visual pursuer saw), `plotting` (common helpers and styles), `partition_figures`
(Fig. 2), `trajectory_figures` (Figs. 8-9, 11, 13, 15a, 17), `camera_figures` (Figs. 10, 12, 14, 15b, 16, 18),
`animation` (the GIF), `results` (results.md, results.json) and `job` (``main(argv)``, the command line).
"""
