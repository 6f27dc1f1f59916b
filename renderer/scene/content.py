"""A token for one set of a mesh's or a texture's arrays, so caches follow contents, not objects."""


class Content:
    """Stands for one set of a mesh's (or a texture's) arrays: made anew whenever one is assigned and
    shared by copies (``copy.copy``), so the GPU keeps one upload per Content, not per object (a copy
    of a loaded mesh is not uploaded again), and an assigned array is uploaded again. Weak-referenceable,
    so a cache entry goes when its arrays do."""

    __slots__ = ("__weakref__",)
