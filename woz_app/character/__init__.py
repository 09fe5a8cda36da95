"""Characters: humanoid naming, skeleton, glTF 2.0 / VRM loading, CPU deformation (pure).

Entry points: :func:`woz_app.character.gltf.load_model` (one model file),
:func:`woz_app.character.character_file.load_character` (a character folder or file),
:class:`woz_app.character.skeleton.Skeleton`, :class:`woz_app.character.model.Character` and
:class:`woz_app.character.deform.Deformer`.
"""
