"""``aerodb run``: the whole cavity-effect and MiRo study of a case, with its report."""

__all__: list[str] = []
