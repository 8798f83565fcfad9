"""Runs in meshcat through Pinocchio's MeshcatVisualizer: the paper's Fig. 5 (reference,
GPI and super-twisting runs side by side), contact forces, playback, live display and a
static HTML export. See docs/view.md.

- ``server.connect(zmq_url=None, port=None) -> MeshcatSession``: a viewer, on a running
  server or on one started here (a one-line UserError when none answers or a port is busy).
- ``review.Review(viewer, {label: RunLog}, ...)``: the scene of saved runs (the camera
  following a walk, footprints); ``.animate()``, ``.legend``, ``.footprints``.
- ``page.static_page(html, title, legend)``: meshcat's static export with a title and a legend.
- ``live.LiveView(viewer, exp)``: the pacer that draws a run while ``loop.run`` runs it.
"""
