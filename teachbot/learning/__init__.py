"""One-shot learning of a demonstrated task (reference §3.3), pure numpy/scipy.

Modules, in the order the learner uses them:

* ``demonstration`` — `teachbot-demonstration/1` records as typed values;
* ``task`` — the introduced task: primitive subtasks with slots and hand actions;
* ``motion`` — averaging filter, angular velocity from quaternions, MSV (eq. 3-1);
* ``signals`` — segmentation signals as plug-in classes (eq. 3-2 and §5.2.3);
* ``phases`` — the motion phases of the brief's contract "What a primitive covers" and
  their transition zones (reach, fine grasp, lift, transport, descent, fine place, retreat, pour);
* ``coverage`` — which phases each primitive's name covers; c_j(t) per sample;
* ``cues`` — vocal cues as evidence with a timing model (eq. 3-11);
* ``segmentation`` — votes (eqs. 3-3, 3-4) and segmentation points (eq. 3-5);
* ``episodes`` — P(E) and false-episode elimination (eq. 3-6);
* ``engagement`` — which object was engaged when; object-name inference;
* ``matching`` — P(S|E) from a data table of verbs and prepositions;
* ``objective`` — J (eqs. 3-8 … 3-12);
* ``refinement`` — second pass: free subtask boundaries move to sub-threshold candidates
  where the subtasks' expected motions put them;
* ``stepwise`` — stage-3 step recordings as extra data and as a coarse hypothesis;
* ``optimizers`` — brute force, coarse-to-fine (Table 3-1), exact dynamic program;
* ``generalization`` — docking poses, Γ_W, frames (eqs. 3-13 … 3-15), blending (3-17, 3-21);
* ``structure`` — conditions, primitive skills, sibling relationships (§3.3.3.2);
* ``failure`` — why a learning failed, as a structured value;
* ``learner`` — the pipeline with retry at lower δ_T, and the `teachbot-learning/1` result.
"""
