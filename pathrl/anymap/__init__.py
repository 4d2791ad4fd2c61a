"""One policy for every map: an env whose agents each carry their own layout, the networks' map inputs, and
the ``experiment=any_map`` training (docs/anymap.md)."""
