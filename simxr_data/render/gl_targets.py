"""OpenGL framebuffers and the supersampling resolve pass (used by :mod:`.backend` only).

Call everything here with the backend's context current. Sizes are (width,
height) in pixels; rows are OpenGL's, bottom-up. Colour is two 8-bit channels
(RG8): the body's luma and its coverage (see :mod:`.shading`). The tile target
has a second colour attachment, one 8-bit channel (R8), that the body program
writes each fragment's body segment into (SMPL-24 joint index + 1, 0 where
nothing is drawn; read back in small windows for the joint labels); it is
neither filtered nor read with the colour.

The resolve box-filters a supersampled colour texture by an integer power of
two ``f`` in one draw: each output pixel takes ``(f / 2)^2`` bilinear samples,
each placed on the shared corner of a 2x2 texel block, so it is the mean of
the f x f texels it covers (the area average ``cv2.INTER_AREA`` gives, within
the 8-bit filtering of the OpenGL implementation). On Mesa's CPU rasteriser
it costs about a third of two chained half-size ``glBlitFramebuffer`` calls,
but still more than reading the tile at full size and shrinking it with OpenCV
(its cost is per texel sampled, not per draw), so the backend resolves in
OpenGL only on hardware renderers, where it costs next to nothing.
"""

from __future__ import annotations

from .platform import configure_platform

configure_platform()  # before anything imports OpenGL
from OpenGL import GL

#: the colour attachment of a tile target that holds the body segments (``segments=True``)
SEGMENT_ATTACHMENT = GL.GL_COLOR_ATTACHMENT1

_FULLSCREEN_VERTEX = """#version 330 core
void main() {  // one triangle covering the viewport, from the vertex index alone
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}
"""

_BOX_FILTER_FRAGMENT = """#version 330 core
uniform sampler2D colour;
uniform int factor;  // a power of two >= 2
out vec4 frag;
void main() {
    vec2 texel = 1.0 / vec2(textureSize(colour, 0));
    vec2 origin = floor(gl_FragCoord.xy) * float(factor);
    vec4 sum = vec4(0.0);
    for (int j = 1; j < factor; j += 2)
        for (int i = 1; i < factor; i += 2)
            sum += texture(colour, (origin + vec2(i, j)) * texel);  // mean of a 2x2 block
    float half_factor = float(factor / 2);
    frag = sum / (half_factor * half_factor);
}
"""


class Framebuffer(int):
    """An OpenGL framebuffer name; ``colour_texture`` is its colour texture (0 if the colour
    is a renderbuffer) and ``renderbuffers`` the renderbuffers it owns."""

    colour_texture: int = 0
    renderbuffers: tuple[int, ...] = ()

    def delete(self) -> None:
        GL.glDeleteFramebuffers(1, [int(self)])
        if self.renderbuffers:
            GL.glDeleteRenderbuffers(len(self.renderbuffers), list(self.renderbuffers))
        if self.colour_texture:
            GL.glDeleteTextures(1, [self.colour_texture])


#: colour formats by channel count: (internal format, pixel format); 3 channels when a scene mesh
#: is drawn with the body (its coverage in the third, see :mod:`.scene_gl`)
COLOUR_FORMATS = {2: (GL.GL_RG8, GL.GL_RG), 3: (GL.GL_RGB8, GL.GL_RGB)}


def texture_sampling(min_filter: int, wrap: int) -> None:
    """The bound 2-D texture's sampling: ``min_filter`` when minified, linear when magnified,
    ``wrap`` at its edges both ways."""
    for name, value in (
        (GL.GL_TEXTURE_MIN_FILTER, min_filter),
        (GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR),
        (GL.GL_TEXTURE_WRAP_S, wrap),
        (GL.GL_TEXTURE_WRAP_T, wrap),
    ):
        GL.glTexParameteri(GL.GL_TEXTURE_2D, name, value)


def make_framebuffer(
    size: tuple[int, int], depth: bool, colour_texture: bool = False, segments: bool = False, channels: int = 2
) -> Framebuffer:
    """A complete framebuffer of ``size``: RG8 colour (RGB8 with ``channels`` 3; a linearly filtered texture if
    ``colour_texture``, else a renderbuffer), if ``segments`` an R8 renderbuffer as the
    second colour attachment (:data:`SEGMENT_ATTACHMENT`; both drawn into, the first
    read), and, if ``depth``, a 24-bit depth buffer."""
    fb = Framebuffer(GL.glGenFramebuffers(1))
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fb)
    renderbuffers = []
    internal_format, pixel_format = COLOUR_FORMATS[channels]
    if colour_texture:
        fb.colour_texture = int(GL.glGenTextures(1))
        GL.glBindTexture(GL.GL_TEXTURE_2D, fb.colour_texture)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, internal_format, *size, 0, pixel_format, GL.GL_UNSIGNED_BYTE, None)
        texture_sampling(GL.GL_LINEAR, GL.GL_CLAMP_TO_EDGE)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, fb.colour_texture, 0)
        GL.glBindTexture(GL.GL_TEXTURE_2D, 0)
    attachments = (
        ([] if colour_texture else [(internal_format, GL.GL_COLOR_ATTACHMENT0)])
        + ([(GL.GL_R8, SEGMENT_ATTACHMENT)] if segments else [])
        + ([(GL.GL_DEPTH_COMPONENT24, GL.GL_DEPTH_ATTACHMENT)] if depth else [])
    )
    for internal, attachment in attachments:
        rb = int(GL.glGenRenderbuffers(1))
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, rb)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, internal, *size)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, attachment, GL.GL_RENDERBUFFER, rb)
        renderbuffers.append(rb)
    fb.renderbuffers = tuple(renderbuffers)
    if segments:  # fragment outputs 0 and 1 go to the colour and the segments (per framebuffer state)
        GL.glDrawBuffers(2, [GL.GL_COLOR_ATTACHMENT0, SEGMENT_ATTACHMENT])
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
    complete = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) == GL.GL_FRAMEBUFFER_COMPLETE
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, 0)
    if not complete:
        fb.delete()
        raise RuntimeError(f"OpenGL: framebuffer of {size[0]}x{size[1]} is incomplete")
    return fb


class BoxResolve:
    """Box-filters the colour texture of ``source`` (``size``) by ``factor`` into a framebuffer
    of ``size / factor`` (:attr:`output`), in one draw."""

    def __init__(self, source: Framebuffer, size: tuple[int, int], factor: int, channels: int = 2):
        from OpenGL.GL import shaders

        W, H = size
        if factor < 2 or factor & (factor - 1) or W % factor or H % factor or not source.colour_texture:
            raise ValueError(f"resolve factor {factor} must be a power of two >= 2 dividing the tile size {size}")
        self.source, self.factor = source, factor
        self.size = (W // factor, H // factor)
        self.output = make_framebuffer(self.size, depth=False, channels=channels)
        self._program = shaders.compileProgram(
            shaders.compileShader(_FULLSCREEN_VERTEX, GL.GL_VERTEX_SHADER),
            shaders.compileShader(_BOX_FILTER_FRAGMENT, GL.GL_FRAGMENT_SHADER),
        )
        self._vao = int(GL.glGenVertexArrays(1))  # core profile: a draw needs a bound vertex array
        GL.glUseProgram(self._program)
        GL.glUniform1i(GL.glGetUniformLocation(self._program, "colour"), 0)
        GL.glUniform1i(GL.glGetUniformLocation(self._program, "factor"), factor)
        GL.glUseProgram(0)

    def run(self) -> None:
        """Filter; :attr:`output` is then bound for reading. Leaves no program, vertex array
        or texture bound, depth test, blending and face culling off (pyrender sets its own)."""
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self.output)
        GL.glViewport(0, 0, *self.size)
        for cap in (GL.GL_DEPTH_TEST, GL.GL_BLEND, GL.GL_CULL_FACE):
            GL.glDisable(cap)
        GL.glUseProgram(self._program)
        GL.glBindVertexArray(self._vao)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        GL.glBindTexture(GL.GL_TEXTURE_2D, self.source.colour_texture)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glBindTexture(GL.GL_TEXTURE_2D, 0)
        GL.glBindVertexArray(0)
        GL.glUseProgram(0)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self.output)

    def delete(self) -> None:
        self.output.delete()
        GL.glDeleteVertexArrays(1, [self._vao])
        GL.glDeleteProgram(self._program)
