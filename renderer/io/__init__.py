"""Files in and out: scene files (TOML), mesh files (through trimesh), images and arrays, the packaged
scenes and data. Imports the scene side only."""
