"""Input devices: tracker sources, the microphone and its speaking detector (DESIGN §6).

Threads, no Qt.  Every sample is time-stamped with the session clock on arrival and handed to
the main loop through a bounded queue.
"""
