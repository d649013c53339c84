"""Generated dynamics of the crane, one module per load variant.

``from cranegen.generated import lumped, sphere, box``.  Regenerate with
``cranegen build``; CI checks with ``cranegen build --check`` that the
committed files equal a fresh build.
"""

VARIANTS = ('lumped', 'sphere', 'box')
