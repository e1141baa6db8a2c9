"""The Lava Processes of the sources (kept in their own folder: Lava's compiler imports
every module beside a Process when it looks for its ProcessModels)."""
