# api: see README (filled in by the api work)
