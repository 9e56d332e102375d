"""The published system's real-robot results (Hyland, Xiao, Onal; docs/design.md, N = 10
trials each): the bar fgtip's estimates are printed next to. (mean, SD across trials)."""

TABLE2 = {
    "box": {"m": (0.707, 0.012), "z_c": (0.1510, 0.0028), "mu_t": (0.149, 0.003)},
    "heart": {"m": (0.242, 0.006), "z_c": (0.1151, 0.0027), "mu_t": (0.253, 0.006)},
    "flashlight": {"m": (0.396, 0.004), "z_c": (0.0938, 0.0012), "mu_t": (0.234, 0.002)},
    "monitor": {"m": (5.274, 0.008), "z_c": (0.2442, 0.0005), "mu_t": (0.614, 0.001)},
}
