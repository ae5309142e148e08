"""The Blender adapter: the only code that touches bpy data (scene in: :mod:`.read`; one run:
:mod:`.run`; scene out: :mod:`.write`; plus bone mapping, strip timing, scene building)."""
