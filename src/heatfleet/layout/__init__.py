"""Factory layouts: WFC pictures of the samples (``wfc``, ``samples``), pictures to layouts under
the constraints (``picture``, ``regions``, ``constraints``, ``generate``, ``from_picture``),
Objects.xml I/O (``objects_xml``), rasterisation and station access (``raster``, ``access``)."""
