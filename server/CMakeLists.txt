# server: see README (filled in by the server work)
