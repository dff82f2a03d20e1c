"""Reading and writing wind data: profile files, radiosonde soundings, bags."""
