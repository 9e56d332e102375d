"""fgtip: non-prehensile estimation of m, z_c, x_c and mu_t by push and press-and-pull tipping."""
