# bench: see README (filled in by the bench work)
