"""Importers: other layouts of press-and-pull recordings -> fgtip.trial/1 directories."""
