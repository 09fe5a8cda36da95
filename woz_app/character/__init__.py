"""Characters: humanoid naming, skeleton, glTF 2.0 / VRM loading, CPU deformation (pure).

Entry points: :func:`woz_app.character.gltf.load_model` (one model file),
:func:`woz_app.character.character_file.load_character` (a character folder or file),
:class:`woz_app.character.skeleton.Skeleton`, :class:`woz_app.character.model.Character` and
:class:`woz_app.character.deform.Deformer`.

Modules (loading and deformation side):

* ``container``: GLB/JSON, buffers, accessors (sparse, strided, normalised);
* ``gltf``: the one loader for glTF 2.0 / VRM 1.0 / VRM 0.x / VRMA → ``Character``;
* ``vrm``: humanoid, expressions and lookAt of the VRM extensions;
* ``skeleton``: the node hierarchy and the rest-relative Pose convention;
* ``model``: the value types of a loaded character;
* ``animation``: glTF sampler evaluation on a file's own nodes;
* ``deform``: morph targets + linear blend skinning (numpy/scipy);
* ``summary``: what ``woz-app inspect`` reports;
* ``character_file``: ``character.toml`` and :func:`load_character`.

Clips (BVH, glTF/VRMA animations → ``ClipData``) live in ``bvh``, ``bvh_clip``,
``gltf_clips``, ``vrma``, ``clip_files``, ``retarget`` and ``fitting``; where the bundled
character lives in ``bundled`` (its builder is ``tools/character_builder``, outside the wheel).
"""
