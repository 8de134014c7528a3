"""Parts: upload, storage and the cached geometry of part meshes."""
