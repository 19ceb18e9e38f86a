"""Worked examples of your own blocks (docs/guide/writing-a-block.md): run them from the checkout
root."""
