"""What a frame shows, as plain data, one floor below both the randomiser and the renderer.

* :mod:`.description` - the body's surface, lights, room, background and the frame's scene;
* :mod:`.cubemap` - the background's cube-map convention and where a ray falls in it;
* :mod:`.lookup` - bilinear lookups of an image at any number of points.

:mod:`simxr_data.randomize` draws these values; :mod:`simxr_data.render` draws them.
"""
