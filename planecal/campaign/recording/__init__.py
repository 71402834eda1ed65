"""The campaign's Rerun recording, `recording.rrd`, read from a finished campaign folder.

Owns the recording writer (`rerun_log`: robots with meshes, postures, time series), the blueprint
(`blueprint`), the contacts (`contacts`), curves and tables (`curves`), the summary document
(`summary`) and the stage that writes it all (`stage`). May import: the campaign folder
(`planecal.campaign.workdir`), `planecal.calib`, `planecal.models`, `planecal.sim.world`.
"""
