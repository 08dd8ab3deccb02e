"""Words of the messages, written once."""


def plural(n, word, many=None):
    """``"1 run"``, ``"2 runs"``, ``"10,000 runs"``: a count and its noun (``many``: an
    irregular plural)."""
    return f"{n:,} {word if n == 1 else many or word + 's'}"
